"""Assemble an FMU archive: modelDescription.xml, one binary per platform, sources/ and documentation/.

Usage: python fmu-src/package.py MODEL_ID MODEL_DESCRIPTION.xml FMI_INCLUDE_DIR OUT.fmu
           --binary PLATFORM=FILE [--binary PLATFORM=FILE ...] --sources SOURCE...

PLATFORM is an FMI 2.0 platform folder (linux64, win64, win32, darwin64); FILE goes to
binaries/PLATFORM/MODEL_ID.<so|dll|dylib>. The archive is deterministic (fixed timestamps, sorted
entries) so that the same inputs always give the same bytes.
"""
from __future__ import annotations

import argparse
import zipfile
from pathlib import Path

FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")

# FMI 2.0 section 2.4: the platform folders and the shared-library extension each one uses
EXTENSIONS = {"linux64": ".so", "darwin64": ".dylib", "win64": ".dll", "win32": ".dll"}

DOC = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{mid}</title></head><body>
<h1>{mid}</h1>
<p>FMI 2.0 Model Exchange and Co-Simulation FMU of the glue-dosing toolchain.
Variables, units and defaults are listed in <code>modelDescription.xml</code>.</p>
<p>Binaries: {platforms}.</p>
<h2>Building the binary from <code>sources/</code></h2>
<p>Every file needed is in <code>sources/</code> (the FMI 2.0 headers included), and
<code>modelDescription.xml</code> lists the C files to compile (<code>SourceFiles</code>), so FMI tools
that build source FMUs (e.g. <code>fmpy compile {mid}.fmu</code>) do it by themselves. By hand, on Linux:</p>
<pre>cd sources
gcc -std=c99 -O2 -shared -fPIC -fvisibility=hidden -I. -o {mid}.so *.c -lm
mkdir -p ../binaries/linux64 &amp;&amp; cp {mid}.so ../binaries/linux64/</pre>
<p>On macOS: <code>clang -std=c99 -O2 -dynamiclib -fvisibility=hidden -I. -o {mid}.dylib *.c</code> into
<code>binaries/darwin64/</code>; on Windows (MinGW-w64):
<code>gcc -std=c99 -O2 -shared -I. -o {mid}.dll *.c</code> into <code>binaries/win64/</code>.</p>
<p>Only the <code>fmi2*</code> functions are exported; no global mutable state, so any number of
instances can live in one process.</p>
</body></html>
"""


def _add(zf: zipfile.ZipFile, name: str, data: bytes) -> None:
    info = zipfile.ZipInfo(name, date_time=(2018, 10, 23, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    binary = name.startswith("binaries/")
    info.external_attr = (0o755 if binary else 0o644) << 16
    zf.writestr(info, data)


def package(model_id: str, model_description: Path, binaries: dict[str, Path], fmi_include: Path, out: Path,
            sources: list[Path]) -> None:
    """Write the FMU archive `out` (through a temporary name, then rename).

    `binaries` maps an FMI 2.0 platform folder name to the shared library built for it.
    """
    if not binaries:
        raise SystemExit("package.py: no --binary given")
    entries: dict[str, bytes] = {
        "modelDescription.xml": model_description.read_bytes(),
        "documentation/index.html": DOC.format(mid=model_id, platforms=", ".join(sorted(binaries))).encode(),
    }
    for platform, binary in binaries.items():
        if platform not in EXTENSIONS:
            raise SystemExit(f"package.py: unknown platform '{platform}' (one of {', '.join(EXTENSIONS)})")
        entries[f"binaries/{platform}/{model_id}{EXTENSIONS[platform]}"] = binary.read_bytes()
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


def _binary(arg: str) -> tuple[str, Path]:
    platform, sep, path = arg.partition("=")
    if not sep or not path:
        raise argparse.ArgumentTypeError(f"--binary wants PLATFORM=FILE, got '{arg}'")
    return platform, Path(path)


def main() -> None:
    """Command line: see the module docstring."""
    ap = argparse.ArgumentParser(prog="package.py", description=__doc__.split("\n")[0])
    ap.add_argument("model_id")
    ap.add_argument("model_description", type=Path)
    ap.add_argument("fmi_include", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--binary", type=_binary, action="append", default=[], metavar="PLATFORM=FILE")
    ap.add_argument("--sources", type=Path, nargs="+", default=[])
    a = ap.parse_args()
    binaries = dict(a.binary)
    if len(binaries) != len(a.binary):
        raise SystemExit("package.py: a platform is given twice in --binary")
    package(a.model_id, a.model_description, binaries, a.fmi_include, a.out, a.sources)


if __name__ == "__main__":
    main()
