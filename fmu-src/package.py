"""Assemble an FMU archive: modelDescription.xml, the Linux binary, sources/ and documentation/.

Usage: python fmu-src/package.py MODEL_ID MODEL_DESCRIPTION.xml BINARY.so FMI_INCLUDE_DIR OUT.fmu SOURCE...

The archive is deterministic (fixed timestamps, sorted entries) so that the
same sources always give the same bytes.
"""
from __future__ import annotations

import sys
import zipfile
from pathlib import Path

FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")

DOC = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{mid}</title></head><body>
<h1>{mid}</h1>
<p>FMI 2.0 Model Exchange and Co-Simulation FMU of the glue-dosing toolchain.
Variables, units and defaults are listed in <code>modelDescription.xml</code>.</p>
<h2>Building the binary from <code>sources/</code></h2>
<p>Every file needed is in <code>sources/</code> (the FMI 2.0 headers included). On Linux:</p>
<pre>cd sources
gcc -std=c99 -O2 -shared -fPIC -fvisibility=hidden -I. -o {mid}.so *.c -lm
mkdir -p ../binaries/linux64 &amp;&amp; cp {mid}.so ../binaries/linux64/</pre>
<p>Only the <code>fmi2*</code> functions are exported; no global mutable state, so any number of
instances can live in one process.</p>
</body></html>
"""


def _add(zf: zipfile.ZipFile, name: str, data: bytes) -> None:
    info = zipfile.ZipInfo(name, date_time=(2018, 10, 23, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
    zf.writestr(info, data)


def package(model_id: str, model_description: Path, binary: Path, fmi_include: Path, out: Path,
            sources: list[Path]) -> None:
    """Write the FMU archive `out` (through a temporary name, then rename)."""
    entries: dict[str, bytes] = {
        "modelDescription.xml": model_description.read_bytes(),
        f"binaries/linux64/{model_id}.so": binary.read_bytes(),
        "documentation/index.html": DOC.format(mid=model_id).encode(),
    }
    for header in FMI_HEADERS:
        entries[f"sources/{header}"] = (fmi_include / header).read_bytes()
    for src in sources:
        name = f"sources/{src.name}"
        if name in entries:
            raise SystemExit(f"package.py: two source files are named {src.name}")
        entries[name] = src.read_bytes()
    tmp = out.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w") as zf:
        for name in sorted(entries):
            _add(zf, name, entries[name])
    tmp.replace(out)


if __name__ == "__main__":
    if len(sys.argv) < 7:
        raise SystemExit(__doc__)
    mid, md, so, inc, out, *srcs = sys.argv[1:]
    package(mid, Path(md), Path(so), Path(inc), Path(out), [Path(s) for s in srcs])
