"""The libFuzzer seed corpus (tests/fuzz/corpus/<model>) is what tests/fuzz/make_corpus.py writes for the built
models: the model seeds (the minimum-time path with the estimates and the robust path of issue 31) set variables
by their index in the model's variable table, so a variable added or moved makes them stale."""
from __future__ import annotations

import sys

import pytest

from fmuutil import ROOT

sys.path.insert(0, str(ROOT / "tests" / "fuzz"))
import make_corpus  # noqa: E402


@pytest.mark.parametrize("model", make_corpus.MODELS)
def test_the_seed_corpus_is_what_make_corpus_writes(model):
    expected = make_corpus.seeds(model)
    folder = make_corpus.CORPUS / model
    assert (folder / "cs_life").is_file() and expected
    stale = [n for n, data in expected.items() if not (folder / n).is_file() or (folder / n).read_bytes() != data]
    assert not stale, f"{model}: seeds {stale} differ from tests/fuzz/make_corpus.py: run it (after make fmus)"
    extra = sorted(p.name for p in folder.iterdir() if p.name not in expected)
    assert not extra, f"{model}: {extra} are not written by tests/fuzz/make_corpus.py"


def test_the_controllers_with_the_robust_path_get_its_seed():
    assert "adaptive_box" in make_corpus.seeds("HgoSmcDsc") and "adaptive_box" in make_corpus.seeds("BacksteppingSmc")
    assert "adaptive_box" not in make_corpus.seeds("Pid")
    assert "adaptive_sums" in make_corpus.seeds("HgoSmcDsc") and "adaptive_sums" in make_corpus.seeds("BacksteppingSmc")
