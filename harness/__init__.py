"""Co-simulation harness of the glue-dosing FMU toolchain (fmpy based)."""
