"""The nominal plant's floor under the combined box's targets (harness/tune/joint_floor.py) against a
first-order lag, where the fastest input and the feasible gain intervals are analytic."""
import math

import pytest

from harness.tune.floor import Move
from harness.tune.joint_floor import Box, Knowledge, main, nominal_bracket
from test_floor import H, LAG, on_grid      # the first-order lag y' = u - y, the grid of its analytic floors

MOVE = Move(0.0, 1.0, -2.0, 2.0)
NEVER = 2.9                          # the gain is never told exactly within the 3 s horizon


def floor(box: Box, know: Knowledge) -> float:
    """The earliest settling found feasible (inf if none by L + box.settle)."""
    return nominal_bracket(LAG, MOVE, box, know, h=H, tail=3.0, check=1, resolution=H)[1]


def full_input_time(y_from: float = 0.0) -> float:
    """From y_from under u = 2: when y = 2 - (2 - y_from) e^-t reaches the band's near edge 0.98."""
    return math.log((2.0 - y_from) / (2.0 - 0.98))


def test_the_gain_told_at_once_leaves_full_input_then_hold():
    t = floor(Box(0.0, (0.8, 1.2), 2.0), Knowledge((), 0.0, 0.0))
    assert abs(t - on_grid(full_input_time())) < 1e-9


def test_an_interval_never_resolved_is_feasible_only_while_both_edges_fit_the_bands():
    """One input for the nominal gain 1 (band [0.98, 1.005]) and for 1 - 2e (box: >= 0.98 at rest): the input u
    at rest needs (1 - 2e) u >= 0.98 and u <= 1.005, i.e. e <= (1 - 0.98 / 1.005) / 2 = 0.01244; the upper edge
    1 + 2e (<= 1.02 with u >= 0.98) allows e <= 0.0204."""
    box = Box(0.0, (0.9, 1.1), 2.0)
    assert floor(box, Knowledge(((0.0, 0.012),), NEVER, 0.0)) < math.inf
    assert floor(box, Knowledge(((0.0, 0.013),), NEVER, 0.0)) == math.inf


def test_an_edge_outside_the_box_on_its_side_needs_no_target():
    """A box with no gain below 1: only the upper edge 1 + 2e is held, so e <= 0.0204 (not 0.01244)."""
    box = Box(0.0, (1.15,), 2.0)
    assert floor(box, Knowledge(((0.0, 0.013),), NEVER, 0.0)) < math.inf
    assert floor(box, Knowledge(((0.0, 0.021),), NEVER, 0.0)) == math.inf


def test_an_edge_is_freed_once_a_firmer_estimate_tells_it_apart():
    """Stages +-5 % from 0 s and +-e from 0.5 s, never exact: the 0.9 and 1.1 plants share the nominal input only
    until 0.5 s (then their own), so feasibility is the last stage's alone, e <= 0.01244 as above (were 0.9 held
    to the nominal input for good, 0.9 u >= 0.98 with u <= 1.005 would be infeasible)."""
    box = Box(0.0, (0.85, 1.15), 2.0)
    assert floor(box, Knowledge(((0.0, 0.05), (0.5, 0.012)), NEVER, 0.0)) < math.inf
    assert floor(box, Knowledge(((0.0, 0.05), (0.5, 0.013)), NEVER, 0.0)) == math.inf


def test_the_first_stage_edge_holds_the_nominal_plant_until_the_next_stage():
    """+-5 % until 1.2 s: the 1.1 plant is 1.1 times the nominal one until then, so the nominal plant may be at
    most 1.02 / 1.1 = 0.927; full input from there reaches 0.98 after ln(1.073 / 1.02)."""
    box = Box(0.0, (0.85, 1.15), 2.0)
    t = floor(box, Knowledge(((0.0, 0.05), (1.2, 0.001)), NEVER, 0.0))
    assert abs(t - on_grid(1.2 + full_input_time(1.02 / 1.1))) < 1e-9


def test_nothing_told_before_the_response_is_seen():
    """Until 0.7 s every plant shares the input: the 1.2 plant is 1.2 times the nominal one, so the nominal
    plant may be at most 1.02 / 1.2 = 0.85 then; told at 0.3 s it loses nothing (full input gives 0.52)."""
    t = floor(Box(0.0, (1.2,), 2.0), Knowledge((), 0.0, 0.7))
    assert abs(t - on_grid(0.7 + full_input_time(0.85))) < 1e-9
    assert abs(floor(Box(0.0, (1.2,), 2.0), Knowledge((), 0.0, 0.3)) - on_grid(full_input_time())) < 1e-9


def test_the_bracket_is_infeasible_at_its_lower_end():
    lo, hi = nominal_bracket(LAG, MOVE, Box(0.0, (1.2,), 2.0), Knowledge((), 0.0, 0.7), h=H, tail=3.0, check=1,
                             resolution=H)
    assert abs(hi - lo - H) < 1e-9 and abs(hi - on_grid(0.7 + full_input_time(0.85))) < 1e-9


@pytest.mark.parametrize("args, words", [
    (["--known", "1.0:4", "--exact", "0.5"], "times [1.0, 0.5]"),
    (["--known", "1.0:2", "--known", "1.2:3", "--exact", "2"], "errors [0.02, 0.03]"),
    (["--known", "0.1:4", "--exact", "2"], "from --seen 0.3"),
    (["--cramer-rao", "1,0"], "rising"),
    (["--cramer-rao", "1,2", "--exact", "3"], "not both"),
    (["--exact", "1", "--to", "-10"], "--to > 0"),
    (["--exact", "1", "--check", "0"], "--check >= 1"),
    (["--exact", "1", "--step", "0"], "--step > 0"),
    ([], "give --exact"),
])
def test_the_command_names_bad_knowledge(capsys, args, words):
    assert main(args) == 2
    assert words in capsys.readouterr().err


def test_the_command_refuses_a_malformed_stage(capsys):
    with pytest.raises(SystemExit):
        main(["--known", "1.0", "--exact", "2"])
    assert "TIME:ERROR_PERCENT" in capsys.readouterr().err
