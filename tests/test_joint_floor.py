"""The nominal plant's floor under the combined box's targets (harness/tune/joint_floor.py) against a
first-order lag, where the fastest input and the feasible gain intervals are analytic."""
import math

import pytest

from harness.tune.floor import Lags, Move
from harness.tune.joint_floor import Box, Knowledge, main, nominal_floor

LAG = Lags((1.0,), (1.0,))          # y' = (u - y) / 1 s
H = 0.05
MOVE = Move(0.0, 1.0, -2.0, 2.0)


def floor(box: Box, know: Knowledge) -> float:
    return nominal_floor(LAG, MOVE, box, know, h=H, tail=3.0, check=1, resolution=H)


def on_grid(t: float) -> float:
    """The first communication point at or after t."""
    return math.ceil(t / H - 1e-9) * H


def test_the_gain_and_delay_told_at_once_leave_full_input_then_hold():
    t = floor(Box(0.0, 0.0, (0.8, 1.2), 2.0), Knowledge((), 0.0, 0.0))
    assert abs(t - on_grid(-math.log(1 - 0.98 / 2.0))) < 1e-9       # y = 2 (1 - e^-t) reaches 0.98


def test_an_interval_never_resolved_is_feasible_only_while_both_edges_fit_the_bands():
    """One input for the nominal gain 1 (band [0.98, 1.005]) and for 1 - 2e (box: >= 0.98 at rest): the input u
    at rest needs (1 - 2e) u >= 0.98 and u <= 1.005, i.e. e <= (1 - 0.98 / 1.005) / 2 = 0.01244; the upper edge
    1 + 2e (<= 1.02 with u >= 0.98) allows e <= 0.0204."""
    never = 2.9                                                     # the gain is never told exactly
    assert floor(Box(0.0, 0.0, (), 2.0), Knowledge(((0.0, 0.012),), never, 0.0)) < math.inf
    assert floor(Box(0.0, 0.0, (), 2.0), Knowledge(((0.0, 0.013),), never, 0.0)) == math.inf


def test_an_edge_is_freed_once_a_firmer_estimate_tells_it_apart():
    """Stages +-5 % from 0 s and +-e from 0.5 s, never exact: the 0.9 and 1.1 plants share the nominal input only
    until 0.5 s (then their own), so feasibility is the last stage's alone, e <= 0.01244 as above (were 0.9 held
    to the nominal input for good, 0.9 u >= 0.98 with u <= 1.005 would be infeasible)."""
    never = 2.9
    assert floor(Box(0.0, 0.0, (), 2.0), Knowledge(((0.0, 0.05), (0.5, 0.012)), never, 0.0)) < math.inf
    assert floor(Box(0.0, 0.0, (), 2.0), Knowledge(((0.0, 0.05), (0.5, 0.013)), never, 0.0)) == math.inf


def test_a_delay_told_late_holds_the_nominal_plant_below_what_the_high_gain_may_reach():
    """Until 0.7 s every plant shares the input: the 1.2 plant is 1.2 times the nominal one, so the nominal
    plant may be at most 1.02 / 1.2 = 0.85 then; full input from there reaches 0.98 after ln(1.15 / 1.02)."""
    t = floor(Box(0.0, 0.0, (1.2,), 2.0), Knowledge((), 0.0, 0.7))
    assert abs(t - on_grid(0.7 + math.log((2.0 - 0.85) / (2.0 - 0.98)))) < 1e-9
    # the same with the delay told at 0.3 s: the 1.2 plant at full input reaches only 0.62, no cost
    early = floor(Box(0.0, 0.0, (1.2,), 2.0), Knowledge((), 0.0, 0.3))
    assert abs(early - on_grid(-math.log(1 - 0.98 / 2.0))) < 1e-9


def test_a_longer_delay_sharing_the_input_costs_a_first_order_lag_nothing():
    """The long delay's plants get the nominal plant's input until its response is seen (0.3 s), then their own:
    a first-order lag stops at once, so the nominal plant keeps its full-input floor."""
    t = floor(Box(0.0, 1.0, (1.2,), 2.0), Knowledge((), 0.0, 0.3))
    assert abs(t - on_grid(-math.log(1 - 0.98 / 2.0))) < 1e-9


def test_the_command_names_bad_knowledge(capsys):
    assert main(["--known", "1.0:4", "--exact", "0.5"]) == 2
    assert "times [1.0, 0.5]" in capsys.readouterr().err
    assert main(["--known", "1.0:2", "--known", "1.2:3", "--exact", "2"]) == 2
    assert "errors [0.02, 0.03]" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--known", "1.0", "--exact", "2"])
    assert "TIME:ERROR_PERCENT" in capsys.readouterr().err
