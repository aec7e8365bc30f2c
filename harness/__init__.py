"""Co-simulation harness of the glue-dosing FMU toolchain (fmpy based)."""
from __future__ import annotations

import signal as _signal

__version__ = "0.2.0"

# numpy's BLAS starts worker threads when it is imported, and they block no signal: the kernel may hand a
# Ctrl-C to one of them, which interrupts no system call of the main thread (a wait on a child's pipe then
# goes on). Threads inherit the signal mask, so they are started with SIGINT blocked: it reaches the main
# thread only.
if hasattr(_signal, "pthread_sigmask"):
    _mask = _signal.pthread_sigmask(_signal.SIG_BLOCK, {_signal.SIGINT})
    try:
        import numpy  # noqa: F401
    finally:
        _signal.pthread_sigmask(_signal.SIG_SETMASK, _mask)
