"""Crash and hang isolation (docs/isolation.md).

- `record`: the call record a child process keeps of the FMI call in progress (shared memory, written by
  both stepping loops), so that a crash names the instance, the FMU file, the call and the time.
- `runner`: runs harness work in a child process (`harness run`, and every run of a sweep or a tuning); a
  fatal signal or a call that never returns ends that child and costs only the run in flight.
- `remote`: one FMU instance in a process of its own (`isolation = "process"`, `--isolate`), with the
  interface of fmpy's FMU2Slave.
"""
