"""How much floating-point contraction changes the aarch64 results (docs/interop.md, "Platforms").

Rebuilds each model's FMI 2.0 aarch64-linux binary without -ffp-contract=off (zig's default contracts
a*b+c into fused multiply-adds, which aarch64 has and baseline x86_64 has not), runs the step responses of
tests/test_platforms.py under qemu-aarch64 and prints the largest relative difference to x86_64.
Needs `make fmus importers` and qemu-aarch64; writes only under build/platform-tests/.

    .venv/bin/python tests/importer/contraction.py
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import test_platforms as tp  # noqa: E402  (the step responses and the importer commands)
from fmuutil import ROOT  # noqa: E402


def model_sources(model: str) -> tuple[str, list[str]]:
    """(model folder, its C files and shared sources) from build/models.txt and the FMU's sources/."""
    folder = dict(line.split() for line in (ROOT / "build" / "models.txt").read_text().splitlines())[model]
    work, _variables, _guid = tp.unpacked_fmu(model, 2)
    return folder, sorted(str(p) for p in (work / "sources").glob("*.c"))


def main() -> None:
    """Print, per model, how the contracted aarch64 build differs from the x86_64 one."""
    import fmpy
    inc = Path(fmpy.__file__).parent / "c-code"
    for model in tp.MODELS:
        folder, sources = model_sources(model)
        work = tp.unpacked_fmu(model, 2)[0]
        lib = work / "binaries" / "aarch64-linux" / f"{model}.so"
        subprocess.run([sys.executable, "-m", "ziglang", "cc", "-target", "aarch64-linux-gnu.2.17", "-std=c99", "-O2",
                        "-fvisibility=hidden", "-fPIC", "-shared", f"-I{inc}", f"-I{work / 'sources'}", "-o", str(lib),
                        *sources, "-lm"], check=True, cwd=ROOT)
        arm, x86 = tp.run_importer(model, 2, "aarch64-linux"), tp.native_response(model)
        rel = np.max(np.abs(arm - x86) / np.maximum(np.abs(x86), np.finfo(float).tiny))
        print(f"{model} ({folder}): {np.sum(arm != x86)} of {arm.size} values differ, max relative {rel:.2g}")


if __name__ == "__main__":
    main()
