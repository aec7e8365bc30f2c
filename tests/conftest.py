"""pytest configuration: the FMU archives extracted by the tests are removed at the end of the session."""


def pytest_sessionfinish(session, exitstatus):
    import fmuutil
    fmuutil.cleanup()
