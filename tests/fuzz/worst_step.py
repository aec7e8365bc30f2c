"""Benchmark: the largest single fmi2DoStep the layer accepts (1e7 RK4 sub-steps, solver.c FMU_MAX_SUBSTEPS),
timed through each built .fmu; prints one line per case. Run: .venv/bin/python tests/fuzz/worst_step.py
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))       # tests/ (fmuutil)
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))       # repository root (harness)

from fmuutil import Fmu, cleanup  # noqa: E402

SUBSTEPS = 1e7
CASES = [
    ("GlueDosingPlant", {}, {"u": 98.0}),
    ("GlueDosingPlant", {"dead_time": 2.65, "noise_sd": 0.01, "disturbance": 2}, {"u": 98.0}),
    ("HgoSmcDsc", {}, {"y": 3.0, "yd": 10.0}),
    ("BacksteppingSmc", {}, {"y": 3.0, "yd": 10.0}),
    ("Pid", {}, {"y": 3.0, "yd": 10.0}),
]


def worst_step_seconds(model: str, params: dict, inputs: dict, repeats: int = 2) -> float:
    """Best-of-`repeats` wall time of one doStep of 1e7 sub-steps (h = 10 s, solver_step = 1e-6 s)."""
    best = float("inf")
    for _ in range(repeats):
        inst = Fmu(model, logging_on=False).init(solver_step=1e-6, **params)
        inst.set(**inputs)
        t0 = time.perf_counter()
        inst.fmu.doStep(0.0, SUBSTEPS * 1e-6)
        best = min(best, time.perf_counter() - t0)
        inst.free()
    return best


def main() -> None:
    """Print the worst-case doStep time of every case."""
    for model, params, inputs in CASES:
        extra = ", ".join(f"{k}={v}" for k, v in params.items()) or "defaults"
        print(f"{model:16s} ({extra}): one doStep of 1e7 RK4 sub-steps takes "
              f"{worst_step_seconds(model, params, inputs):.2f} s")
    cleanup()


if __name__ == "__main__":
    main()
