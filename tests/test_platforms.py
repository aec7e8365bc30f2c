"""Every FMU on every FMI 2.0 desktop platform, tested on the built .fmu archives:

- each binary is a shared library of its platform exporting exactly the fmi2 functions (lief), and the
  linux64 one needs no glibc symbol newer than 2.17;
- our C importer (tests/importer) runs a Co-Simulation step response of each binary: natively for linux64
  (checked against fmpy), under wine for win64/win32, which must equal linux64 to 1e-12;
- `fmpy compile` rebuilds a working linux64 binary from sources/ alone, with bit-identical results;
- the container FMU declares only platforms that its own binary and all its components carry.
darwin64 cannot be run here: only its format, libraries and exports are checked.
"""
from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import sys
import zipfile
from functools import cache
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from fmuutil import MODELS, ROOT, fmu_path, run_cs
from harness import scenario
from harness.export import container

lief = pytest.importorskip("lief")
lief.logging.disable()

PLATFORMS = {"linux64": ".so", "win64": ".dll", "win32": ".dll", "darwin64": ".dylib"}
IMPORTER = ROOT / "build" / "importer"
WINEPREFIX = ROOT / "build" / "wine"
STEP = 1e-3
# the step each response is run with: the plant's from rest with u = 98 (30 Hz operating point) and the
# paper's disturbance 0.1 sin 4t + 0.1 cos 6t (exercises each platform's libm), the controllers' with
# constant y = 1, yd = 10
RESPONSE = {"GlueDosingPlant": ({"u": 98.0}, {"disturbance": 1}, 5.0)}
CONTROLLER_RESPONSE = ({"yd": 10.0, "y": 1.0}, {}, 1.0)


@cache
def fmi2_functions() -> frozenset[str]:
    """The FMI 2.0 function names, read from the standard's header shipped with fmpy."""
    header = Path(fmpy.__file__).parent / "c-code" / "fmi2Functions.h"
    return frozenset(re.findall(r"#define (fmi2\w+)\s+fmi2FullName\(", header.read_text()))


def binary(model: str, platform: str) -> bytes:
    with zipfile.ZipFile(fmu_path(model)) as z:
        return z.read(f"binaries/{platform}/{model}{PLATFORMS[platform]}")


@pytest.mark.parametrize("model", MODELS)
def test_fmu_carries_every_desktop_platform(model):
    names = set(zipfile.ZipFile(fmu_path(model)).namelist())
    for platform, ext in PLATFORMS.items():
        assert f"binaries/{platform}/{model}{ext}" in names
    assert len(fmi2_functions()) == 44


@pytest.mark.parametrize("platform", sorted(PLATFORMS))
@pytest.mark.parametrize("model", MODELS)
def test_binary_is_a_library_of_its_platform_exporting_exactly_fmi2(model, platform):
    b = lief.parse(list(binary(model, platform)))
    assert b is not None
    if platform == "linux64":
        assert isinstance(b, lief.ELF.Binary) and b.header.machine_type == lief.ELF.ARCH.X86_64
        assert b.header.file_type == lief.ELF.Header.FILE_TYPE.DYN
        exported = {s.name for s in b.exported_symbols}
    elif platform in ("win64", "win32"):
        machine = lief.PE.Header.MACHINE_TYPES.AMD64 if platform == "win64" else lief.PE.Header.MACHINE_TYPES.I386
        assert isinstance(b, lief.PE.Binary) and b.header.machine == machine
        assert b.header.has_characteristic(lief.PE.Header.CHARACTERISTICS.DLL)
        exported = {e.name for e in b.get_export().entries}
        # only the Windows kernel and the Universal C Runtime (part of Windows 10 and later)
        for lib in b.libraries:
            assert lib.lower() == "kernel32.dll" or lib.startswith("api-ms-win-crt-"), lib
    else:
        assert isinstance(b, lief.MachO.Binary) and b.header.cpu_type == lief.MachO.Header.CPU_TYPE.X86_64
        assert b.header.file_type == lief.MachO.Header.FILE_TYPE.DYLIB
        exported = {s.name[1:] for s in b.exported_symbols}    # C names carry a leading '_' on Mach-O
        libs = [lib.name for lib in b.libraries]               # its own install name, then what it links
        assert libs == [f"@rpath/{model}.dylib", "/usr/lib/libSystem.B.dylib"], libs
        # the two symbols every Mach-O dylib's linker defines for its own header, not functions
        exported -= {"_mh_dylib_header", "__dso_handle"}
    assert exported == fmi2_functions()


@pytest.mark.parametrize("model", MODELS)
def test_linux64_needs_no_glibc_newer_than_2_17(model):
    b = lief.parse(list(binary(model, "linux64")))
    versions = set()
    for s in b.dynamic_symbols:
        if s.has_version and s.symbol_version.has_auxiliary_version:
            versions.add(s.symbol_version.symbol_version_auxiliary.name)
    glibc = [tuple(map(int, v.split("_", 1)[1].split("."))) for v in versions if v.startswith("GLIBC_")]
    assert glibc and max(glibc) <= (2, 17), sorted(versions)
    assert {lib for lib in b.libraries} <= {"libc.so.6", "libm.so.6"}


# ---- step responses through our C importer ------------------------------------------------------------

def response_setup(model: str) -> tuple[dict[str, float], dict[str, int], float]:
    """(Real inputs, Integer parameters, stop time) of the model's step response."""
    return RESPONSE.get(model, CONTROLLER_RESPONSE)


@cache
def unpacked_fmu(model: str) -> tuple[Path, dict, str]:
    """The FMU extracted under build/ (wine sees it as Z:), its variables and its GUID."""
    work = ROOT / "build" / "platform-tests" / model
    shutil.rmtree(work, ignore_errors=True)
    zipfile.ZipFile(fmu_path(model)).extractall(work)
    md = read_model_description(str(fmu_path(model)))
    return work, {v.name: v for v in md.modelVariables}, md.guid


def outputs(model: str) -> list[str]:
    _work, variables, _guid = unpacked_fmu(model)
    return [n for n, v in variables.items() if v.causality == "output" and v.type == "Real"]


def importer_command(model: str, platform: str) -> list[str]:
    work, variables, guid = unpacked_fmu(model)
    inputs, integers, stop = response_setup(model)
    lib = work / "binaries" / platform / f"{model}{PLATFORMS[platform]}"
    if platform.startswith("win"):
        exe = IMPORTER / platform / "importer.exe"
        cmd, lib_arg = ["wine", str(exe)], "Z:" + str(lib).replace("/", "\\")
    else:
        exe = IMPORTER / platform / "importer"
        cmd, lib_arg = [str(exe)], str(lib)
    assert exe.exists(), f"{exe} is missing: run make importers"
    cmd += [lib_arg, guid, (work / "resources").as_uri(), repr(STEP), str(int(round(stop / STEP)))]
    for name, value in inputs.items():
        cmd += ["-r", f"{variables[name].valueReference}={value!r}"]
    for name, value in integers.items():
        cmd += ["-i", f"{variables[name].valueReference}={value}"]
    for name in outputs(model):
        cmd += ["-o", str(variables[name].valueReference)]
    return cmd


def wine_env() -> dict[str, str]:
    WINEPREFIX.mkdir(parents=True, exist_ok=True)
    return dict(os.environ, WINEPREFIX=str(WINEPREFIX), WINEDEBUG="-all")


def run_importer(model: str, platform: str) -> np.ndarray:
    """The importer's result: one row per communication point, one column per Real output."""
    r = subprocess.run(importer_command(model, platform), capture_output=True, text=True, timeout=600,
                       env=wine_env() if platform.startswith("win") else None)
    assert r.returncode == 0, r.stderr
    rows = [line.split() for line in r.stdout.splitlines()]
    assert rows and [int(row[0]) for row in rows] == list(range(len(rows)))
    return np.array([[struct.unpack("<d", bytes.fromhex(x)[::-1])[0] for x in row[1:]] for row in rows])


@cache
def linux64_response(model: str) -> np.ndarray:
    return run_importer(model, "linux64")


@pytest.mark.parametrize("model", MODELS)
def test_our_importer_runs_linux64_like_fmpy(model):
    """The importer itself, against fmpy driving the same binary: bit-identical."""
    inputs, integers, stop = response_setup(model)
    ours = linux64_response(model)
    ref = run_cs(model, stop, STEP, outputs(model), inputs={k: (lambda t, v=v: v) for k, v in inputs.items()},
                 params={**inputs, **integers})
    assert ours.shape == (int(round(stop / STEP)) + 1, len(outputs(model)))
    for j, name in enumerate(outputs(model)):
        np.testing.assert_array_equal(ours[:, j], ref[name], err_msg=name)


@cache
def wine_runs(platform: str) -> str | None:
    """None if wine runs `platform` programs here, else the one-line reason why not."""
    if shutil.which("wine") is None:
        return "wine not found (Debian package wine64): Windows binaries not run"
    exe = IMPORTER / platform / "importer.exe"
    r = subprocess.run(["wine", str(exe)], capture_output=True, text=True, timeout=600, env=wine_env())
    if "importer: usage" not in r.stderr:
        return f"wine cannot run {platform} programs here (for win32: Debian package wine32:i386)"
    return None


@pytest.mark.wine
@pytest.mark.parametrize("platform", ["win64", "win32"])
@pytest.mark.parametrize("model", MODELS)
def test_windows_binary_under_wine_equals_linux64(model, platform):
    reason = wine_runs(platform)
    if reason:
        pytest.skip(reason)
    win = run_importer(model, platform)
    lin = linux64_response(model)
    assert win.shape == lin.shape
    np.testing.assert_allclose(win, lin, rtol=1e-12, atol=1e-12)
    if model == "GlueDosingPlant":                       # the disturbance ran: D(0) = 0.1 cos 0 (eq. 16)
        assert win[0, outputs(model).index("D")] == pytest.approx(0.1, abs=1e-15)


# ---- fmpy compile: the source FMU rebuilt by an FMI tool on its own -------------------------------------

@pytest.mark.parametrize("model", MODELS)
def test_source_files_name_every_c_file_of_sources(model):
    md = read_model_description(str(fmu_path(model)))
    (config,) = md.buildConfigurations                         # one for both interfaces (fmpy's reading)
    listed = config.sourceFileSets[0].sourceFiles
    shipped = [n[len("sources/"):] for n in zipfile.ZipFile(fmu_path(model)).namelist()
               if n.startswith("sources/") and n.endswith(".c")]
    assert len(listed) == len(set(listed)) and set(listed) == set(shipped)



@pytest.mark.interop
@pytest.mark.parametrize("model", MODELS)
def test_fmpy_compile_rebuilds_a_binary_with_identical_results(tmp_path, model):
    src = fmu_path(model)
    stripped = tmp_path / f"{model}.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(stripped, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if not item.filename.startswith("binaries/linux64/"):
                zout.writestr(item, zin.read(item))
    bindir = str(Path(sys.executable).parent)                  # fmpy and cmake (PyPI) live in .venv/bin
    env = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get("PATH", ""))
    r = subprocess.run([os.path.join(bindir, "fmpy"), "compile", str(stripped)], capture_output=True,
                       text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert f"binaries/linux64/{model}.so" in zipfile.ZipFile(stripped).namelist()
    inputs, integers, stop = response_setup(model)
    start = {**inputs, **integers}
    a = simulate_fmu(str(src), stop_time=stop, step_size=STEP, start_values=start)
    b = simulate_fmu(str(stripped), stop_time=stop, step_size=STEP, start_values=start)
    assert a.dtype.names == b.dtype.names
    for name in a.dtype.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


# ---- the container FMU: only platforms that it and all its components carry ------------------------------

def container_platforms(fmu: Path) -> tuple[set[str], dict[str, set[str]]]:
    """(platforms of the container's own binary, {component folder: platforms of its binaries})."""
    names = zipfile.ZipFile(fmu).namelist()
    own = {n.split("/")[1] for n in names if n.startswith("binaries/") and not n.endswith("/")}
    comps: dict[str, set[str]] = {}
    for n in names:
        parts = n.split("/")
        if len(parts) == 5 and parts[0] == "resources" and parts[2] == "binaries" and parts[4]:
            comps.setdefault(parts[1], set()).add(parts[3])
    return own, comps


@pytest.mark.parametrize("strip", [None, "darwin64"])
def test_container_declares_only_platforms_all_its_parts_carry(tmp_path, strip):
    sc = scenario.load(ROOT / "scenarios" / "closed_loop_container.toml")[0]
    if strip:                                   # a component without one platform: the container drops it
        plant = tmp_path / "GlueDosingPlant.fmu"
        with zipfile.ZipFile(sc.fmus["plant"].path) as zin, zipfile.ZipFile(plant, "w") as zout:
            for item in zin.infolist():
                if not item.filename.startswith(f"binaries/{strip}/"):
                    zout.writestr(item, zin.read(item))
        sc.fmus["plant"].path = plant
    own, comps = container_platforms(container.build(sc, tmp_path / "Loop.fmu", "Loop")[0])
    carried = set.intersection(*(container.platforms(spec.path) for spec in sc.fmus.values()))
    expected = {"linux64", "win64", "darwin64"} & carried     # the toolbox ships these container binaries
    assert own == expected and (strip is None or strip not in own)
    assert len(comps) == 2
    for folder, carried in comps.items():
        assert own <= carried, folder
