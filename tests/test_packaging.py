"""The project installs with pip: `pip install .` into a fresh virtual environment gives a working console
script and a harness that finds its modules and package data without the source tree."""
import subprocess
import sys
import sysconfig
import venv

import pytest

from fmuutil import FMU_DIR, ROOT


@pytest.mark.slow
def test_pip_install_into_a_fresh_venv_gives_a_working_cli(tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)          # pip of this test run installs into it (--python)
    py = env_dir / "bin" / "python"
    # third-party packages: the pinned ones of this test run (resolving them is pip's job, not ours); our
    # package itself is built from the source tree and installed as a wheel
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    with open(f"{site}/third_party.pth", "w") as f:
        f.write(sysconfig.get_paths()["purelib"] + "\n")
    p = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
                        "--disable-pip-version-check", str(ROOT)], capture_output=True, text=True, env={"PIP_CONSTRAINT": str(ROOT / "constraints.txt"),
                                                                        "PATH": "/usr/bin:/bin"})
    assert p.returncode == 0, p.stdout + p.stderr
    where = subprocess.run([str(py), "-c", "import harness; print(harness.__file__)"], cwd=tmp_path,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert where.startswith(site), f"harness imported from {where}, not from the installed wheel"
    cli = env_dir / "bin" / "glue-harness"
    r = subprocess.run([str(cli), "info", str(FMU_DIR / "GlueDosingPlant.fmu")], cwd=tmp_path,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "GlueDosingPlant" in r.stdout and "L/min" in r.stdout
    bad = subprocess.run([str(cli), "run", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")],
                         cwd=tmp_path, capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("harness: error:"), bad.stderr
