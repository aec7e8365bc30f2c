"""The harness commands documented in README.md and docs/*.md run as written (issue 12).

Every line of a fenced ```sh block that starts with `python -m harness`, `.venv/bin/python -m harness` or
`glue-harness` is run from the repository root, with these changes only: `--out X` goes into a temporary
folder, runs get `--set experiment.stop_time=0.2 --quiet`, sweeps `--stop-after 2 --workers 1` (and a local
cluster instead of `--scheduler ADDRESS`), optional `[...]` parts are included, `...` is dropped and globs are
expanded. Each must exit with 0.
"""
from __future__ import annotations

import glob
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from fmuutil import ROOT

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PREFIXES = (".venv/bin/python -m harness", "python3 -m harness", "python -m harness", ".venv/bin/glue-harness",
            "glue-harness")
SHORT = "experiment.stop_time=0.2"         # divisible by every shipped scenario's step


def commands(text: str) -> list[str]:
    """The harness command lines of the fenced sh/bash/console blocks of a Markdown text."""
    out = []
    for block in re.findall(r"^```(?:sh|bash|shell|console)[^\n]*\n(.*?)^```", text, re.S | re.M):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.strip().removeprefix("$ ")
            line = re.sub(r"\s#\s.*$", "", line).strip()          # trailing comment
            if line.startswith(PREFIXES):
                out.append(line)
    return out


def as_test(line: str, tmp: Path) -> list[str]:
    """argv of `line` for a test run (see the module docstring)."""
    prefix = next(p for p in PREFIXES if line.startswith(p))
    words = [w for w in shlex.split(line[len(prefix):].replace("[", " ").replace("]", " ")) if w != "..."]
    argv, i = [], 0
    while i < len(words):
        w = words[i]
        if w == "--out":
            argv += ["--out", str(tmp / f"o{i}" / Path(words[i + 1].rstrip("/")).name)]
            i += 2
        elif w == "--scheduler":
            i += 2
        else:
            matches = sorted(glob.glob(w, root_dir=ROOT)) if any(c in w for c in "*?") else []
            argv += matches or [w]
            i += 1
    cmd = argv[0] if argv else ""
    if cmd in ("run", "compare", "sweep"):
        argv += ["--set", SHORT, "--quiet"]
    if cmd == "sweep":
        argv += ["--stop-after", "2", "--workers", "1"]
    return [sys.executable, "-m", "harness", *argv]


DOCUMENTED = [(doc.name, line) for doc in DOCS for line in commands(doc.read_text())]


def test_the_readme_documents_harness_commands():
    assert any(name == "README.md" for name, _ in DOCUMENTED)


@pytest.mark.parametrize("doc, line", [pytest.param(d, c, marks=[pytest.mark.slow] + ([pytest.mark.dask] if " sweep " in c
                                                                                   else []))
                                       for d, c in DOCUMENTED], ids=[f"{d}: {c}" for d, c in DOCUMENTED])
def test_documented_command_runs(tmp_path, doc, line):
    argv = as_test(line, tmp_path)
    p = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, f"{doc}: {line}\n{shlex.join(argv[1:])}\n{p.stderr}"


def test_command_extraction():
    text = "```sh\n$ python -m harness run a.toml --out x/ [--set c.k=1 ...]  # note\nmake run\n" \
           ".venv/bin/python -m harness check \\\n  scenarios/*.toml\n```\n```toml\npython -m harness no\n```\n"
    found = commands(text)
    assert found == ["python -m harness run a.toml --out x/ [--set c.k=1 ...]",
                     ".venv/bin/python -m harness check    scenarios/*.toml"]
    argv = as_test(found[0], Path("/t"))
    assert argv[3:] == ["run", "a.toml", "--out", "/t/o2/x", "--set", "c.k=1", "--set", SHORT, "--quiet"]
    assert len(as_test(found[1], Path("/t"))) > 5                   # the glob is expanded


def test_fmpy_options_in_the_docs_exist():
    """Every `--option` given for `fmpy simulate` in the docs is one of fmpy's (not, e.g., --fmi-type)."""
    helptext = subprocess.run([sys.executable, "-c", "from fmpy.cli import main; main()", "simulate",
                               "--help"], capture_output=True, text=True).stdout
    assert "--interface-type" in helptext
    mentioned = set()
    for doc in DOCS:
        for para in re.split(r"\n\s*\n|\n- ", doc.read_text()):
            if "fmpy simulate" in para:
                mentioned |= {o for span in re.findall(r"`([^`]*)`", para) for o in re.findall(r"--[a-z][a-z-]+", span)}
    if not mentioned:
        pytest.skip("the docs give no fmpy simulate command")
    unknown = sorted(o for o in mentioned if o not in helptext)
    assert unknown == []
