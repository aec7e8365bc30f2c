"""FMUs this project did not write, for the typed master's tests: built with pythonfmu (FMI 2.0 CS) and
pythonfmu3 (FMI 3.0 CS) from the classes in tests/data/pyfmus/ (Stair, Echo, Stair3)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SOURCES = Path(__file__).resolve().parent / "data" / "pyfmus"
BUILDERS = {"Stair": "pythonfmu", "Echo": "pythonfmu", "Stair3": "pythonfmu3"}


def build_all(out: Path) -> dict[str, Path]:
    """Build every test FMU into `out`: {model name: .fmu path}."""
    for model, builder in BUILDERS.items():
        subprocess.run([sys.executable, "-m", builder, "build", "-f", str(SOURCES / f"{model}.py"), "-d", str(out)],
                       check=True, capture_output=True)
    return {m: out / f"{m}.fmu" for m in BUILDERS}


def scenario(tmp: Path, body: str, name: str = "s") -> Path:
    """A scenario file `name`.toml in `tmp` with `body` (its FMU paths absolute)."""
    path = tmp / f"{name}.toml"
    path.write_text(f'name = "{name}"\n' + body)
    return path
