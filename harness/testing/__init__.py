"""CI tests of FMU behaviour (docs/ci-testing.md): [expect] checks (expect.py), tolerance tubes (tube.py),
running and golden files (runner.py), JUnit XML (junit.py), report sections (report.py), `harness test`
(command.py), the FMI cross-check layout (crosscheck.py) and the pytest plugin (plugin.py)."""
