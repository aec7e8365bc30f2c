"""FMU states of everything the learned-delay and minimum-time-path work added to the FMU state (issue 32): the
plug-flow pipe history (plant: pipe_volume; controller: the model-flow pipe of delay_model = 1), the dead-time
history, the estimator (delay, gain, refit window) and the path plan. A state taken anywhere -- after a reset,
in initialization mode, at a flow of 0, in transit, mid-refit, mid-plan, after arrival, after a step that
starts a rounding error below the FMU's time -- is accepted again and continues bit for bit, in the instance
that took it (after it ran on) and in a fresh instance (through the serialization).

The libFuzzer finding of issue 32 (tests/fuzz/regressions/pipe_history_step_before_time) was a Co-Simulation
step from a communication point accepted a rounding error below the FMU's time with a step shorter than
that error: the FMU's time went backward, the pipe's last integration point lay before its newest departure
and the FMU refused its own state."""
from __future__ import annotations

import pytest

from fmuutil import Fmu, scenario_variant

H = 0.01
PLANT_OUT = ("y", "y_meas", "transport_delay", "x1")
CTRL_OUT = ("u", "L_hat", "V_hat", "k_hat", "traj_arrival", "xhat1")
L_HAT, V_HAT, K_HAT, ARRIVAL = (len(PLANT_OUT) + CTRL_OUT.index(k) for k in ("L_hat", "V_hat", "k_hat", "traj_arrival"))


DEAD_TIME_PLANT, ADAPTIVE = scenario_variant("dead_time_10ms.toml", "HgoSmcDsc_adaptive")
PIPE_PLANT, TRANSPORT = scenario_variant("transport_delay.toml", "HgoSmcDsc_adaptive")
DEAD_TIME_PLANT["dead_time"] = 3.2                   # the controller is told 2.65 s and learns 3.2 s


class Loop:
    """Plant + controller, Jacobi at H: the controller reads y_meas(t_n), u(t_n) is held over the step."""

    def __init__(self, plant_params: dict, ctrl_params: dict, name: str = "", init: bool = True):
        self.plant = Fmu("GlueDosingPlant", name=f"plant{name}")
        self.ctrl = Fmu("HgoSmcDsc", name=f"controller{name}")
        self.plant_params, self.ctrl_params = plant_params, ctrl_params
        self.t = 0.0
        self.yd = 15.0 if "pipe_volume" in plant_params else 10.0       # the pipe loop starts at 10 L/min
        if init:
            self.enter_init()
            self.exit_init()

    def enter_init(self) -> None:
        for inst, params in ((self.plant, self.plant_params), (self.ctrl, self.ctrl_params)):
            inst.fmu.setupExperiment(startTime=0.0)
            inst.set(**params)
            inst.fmu.enterInitializationMode()

    def exit_init(self) -> None:
        self.plant.fmu.exitInitializationMode()
        self.ctrl.set(y=self.plant.get("y_meas"), yd=self.yd)
        self.ctrl.fmu.exitInitializationMode()

    def steps(self, n: int) -> list[tuple[float, ...]]:
        out = []
        for _ in range(n):
            self.ctrl.set(y=self.plant.get("y_meas"), yd=self.yd)
            self.plant.set(u=self.ctrl.get("u"))
            out.append(tuple(self.plant.get(k) for k in PLANT_OUT) + tuple(self.ctrl.get(k) for k in CTRL_OUT))
            self.plant.fmu.doStep(self.t, H)
            self.ctrl.fmu.doStep(self.t, H)
            self.t += H
        return out

    def states(self) -> tuple[object, object, bytes, bytes]:
        p, c = self.plant.fmu.getFMUstate(), self.ctrl.fmu.getFMUstate()
        return p, c, bytes(self.plant.fmu.serializeFMUstate(p)), bytes(self.ctrl.fmu.serializeFMUstate(c))

    def restore(self, plant_state: object, ctrl_state: object, t: float) -> None:
        self.plant.fmu.setFMUstate(plant_state)
        self.ctrl.fmu.setFMUstate(ctrl_state)
        self.t = t

    def free(self) -> None:
        self.plant.free()
        self.ctrl.free()


def _fresh_from(blobs: tuple[bytes, bytes], t: float, params: tuple[dict, dict]) -> Loop:
    """A new loop, never initialized, that loads the serialized states."""
    other = Loop(*params, name="_other", init=False)
    other.restore(other.plant.fmu.deSerializeFMUstate(blobs[0]), other.ctrl.fmu.deSerializeFMUstate(blobs[1]), t)
    return other


# (plant, controller, seconds before the state, what must hold at the restore point)
MOMENTS = {
    "at_the_start": (DEAD_TIME_PLANT, ADAPTIVE, 0.0, None),
    "response_in_transit": (DEAD_TIME_PLANT, ADAPTIVE, 1.5, lambda r: r[0] == 0.0),
    # the first response reaches the meter at 3.2 s: delay_refine sums its 0.5 s window after it
    "mid_refit": (DEAD_TIME_PLANT, ADAPTIVE, 3.45, lambda r: r[0] != 0.0),
    "mid_plan": (DEAD_TIME_PLANT, ADAPTIVE, 5.0, lambda r: r[ARRIVAL] > 5.0),
    "after_arrival": (DEAD_TIME_PLANT, ADAPTIVE, 14.0, lambda r: 0.0 < r[ARRIVAL] < 14.0),
    "pipe_in_transit": (PIPE_PLANT, TRANSPORT, 1.0, None),
    "pipe_estimated": (PIPE_PLANT, TRANSPORT, 6.0, None),
}


@pytest.mark.parametrize("moment", list(MOMENTS))
def test_closed_loop_state_taken_anywhere_continues_bit_for_bit(moment):
    plant_params, ctrl_params, t_state, holds = MOMENTS[moment]
    loop = Loop(plant_params, ctrl_params)
    loop.steps(int(round(t_state / H)))
    p, c, *blobs = loop.states()
    t = loop.t                                                   # the loop's time, as the importer keeps it
    first = loop.steps(400)
    if holds:
        assert holds(first[0]), first[0]
    loop.restore(p, c, t)                                        # the same instances, after they ran on
    assert loop.steps(400) == first
    other = _fresh_from((blobs[0], blobs[1]), t, (plant_params, ctrl_params))
    assert other.steps(400) == first
    for inst in (other, loop):
        inst.free()


def test_the_estimates_move_in_the_windows_the_moments_are_taken_in():
    """The moments above are where the issue asks for them: the delay estimate changes between 3.2 s and
    the end of the refit window, the plan arrives after 5 s, the volume estimate is made between 1 s and 6 s
    (the step 10 -> 15 L/min of the pipe loop)."""
    loop = Loop(DEAD_TIME_PLANT, ADAPTIVE)
    rows = loop.steps(1500)
    at = {round(k * H, 2): r for k, r in enumerate(rows)}
    assert at[3.45][L_HAT] != at[14.0][L_HAT]                         # timed before 3.45 s, refit after
    assert abs(at[14.0][L_HAT] - 3.2) <= H                            # and learned
    assert at[5.0][ARRIVAL] > 5.0 and at[14.0][ARRIVAL] < 14.0
    loop.free()
    pipe = Loop(PIPE_PLANT, TRANSPORT)
    rows = pipe.steps(700)
    assert rows[100][V_HAT] == rows[0][V_HAT] != rows[600][V_HAT]
    pipe.free()


@pytest.mark.parametrize("params", [ADAPTIVE, TRANSPORT], ids=["dead_time_adaptive", "plug_flow_adaptive"])
def test_state_after_reset_makes_a_run_that_had_histories_a_fresh_one(params):
    """A state taken after fmi2Reset (instantiated: empty histories) loaded into an instance whose histories
    are full leaves nothing of them: initialized and run, it equals a fresh instance's run."""
    plant_params = PIPE_PLANT if params is TRANSPORT else DEAD_TIME_PLANT
    used = Loop(plant_params, params)
    used.steps(500)
    used.plant.fmu.reset()
    used.ctrl.fmu.reset()
    p, c, *blobs = used.states()
    reference = Loop(plant_params, params, name="_ref").steps(600)
    busy = Loop(plant_params, params, name="_busy")
    busy.steps(300)
    busy.restore(p, c, 0.0)
    busy.enter_init()
    busy.exit_init()
    assert busy.steps(600) == reference
    other = _fresh_from((blobs[0], blobs[1]), 0.0, (plant_params, params))
    other.enter_init()
    other.exit_init()
    assert other.steps(600) == reference
    for inst in (used, busy, other):
        inst.free()


def test_state_in_initialization_mode_continues_bit_for_bit():
    loop = Loop(PIPE_PLANT, TRANSPORT, init=False)
    loop.enter_init()
    p, c, *blobs = loop.states()
    loop.exit_init()
    first = loop.steps(500)
    busy = Loop(PIPE_PLANT, TRANSPORT, name="_busy")
    busy.steps(200)
    busy.restore(p, c, 0.0)
    busy.exit_init()
    assert busy.steps(500) == first
    other = _fresh_from((blobs[0], blobs[1]), 0.0, (PIPE_PLANT, TRANSPORT))
    other.exit_init()
    assert other.steps(500) == first
    for inst in (loop, busy, other):
        inst.free()


@pytest.mark.parametrize("u", [0.0, -50.0], ids=["flow_zero", "reverse_flow"])
def test_plant_state_at_a_standing_plug_continues_bit_for_bit(u):
    """From rest with u = 0 (or pumping backward) the plug stands still: L = t - t0 grows, nothing is pumped;
    a state taken there continues identically once the pump starts."""
    plant = Fmu("GlueDosingPlant", name="plant").init(pipe_volume=0.44, dead_time=0.3)
    plant.set(u=u)
    for k in range(100):
        plant.fmu.doStep(k * H, H)
    assert plant.get("x1") <= 0.0 and plant.get("transport_delay") == pytest.approx(1.0)
    state = plant.fmu.getFMUstate()
    blob = bytes(plant.fmu.serializeFMUstate(state))

    def run(inst: Fmu) -> list[tuple[float, ...]]:
        out = []
        for k in range(100, 600):
            inst.set(u=98.0)
            inst.fmu.doStep(k * H, H)
            out.append(tuple(inst.get(v) for v in PLANT_OUT))
        return out

    first = run(plant)
    plant.fmu.setFMUstate(state)
    assert run(plant) == first
    other = Fmu("GlueDosingPlant", name="other")
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    assert run(other) == first
    plant.free()
    other.free()


def _last_successful_time(inst: Fmu) -> float:
    return inst.fmu.getRealStatus(2)                      # fmi2LastSuccessfulTime


@pytest.mark.parametrize("model, params", [
    ("GlueDosingPlant", {"pipe_volume": 0.44, "dead_time": 0.5}),
    ("HgoSmcDsc", TRANSPORT),
    ("HgoSmcDsc", ADAPTIVE),
], ids=["plant_pipe_and_dead_time", "controller_plug_flow", "controller_dead_time"])
def test_steps_from_a_point_a_rounding_error_early_never_move_time_backward(model, params):
    """The finding's cause, called as an importer might: communication points accepted 1e-10 below the FMU's
    time (within the 1e-9 tolerance), steps of 1e-12 s. The time never decreases (before the fix it drifted
    back 1e-10 per step) and every state the FMU gives is accepted again."""
    inst = Fmu(model).init(**params)
    inst.fmu.doStep(0.0, H)
    t_before = _last_successful_time(inst)
    for _ in range(200):
        t = _last_successful_time(inst)
        inst.fmu.doStep(t - 1e-10, 1e-12)
        assert _last_successful_time(inst) >= t
        state = inst.fmu.getFMUstate()
        inst.fmu.setFMUstate(state)
        inst.fmu.freeFMUstate(state)
    assert _last_successful_time(inst) == pytest.approx(t_before + 200 * 1e-12, abs=1e-15)
    blob = bytes(inst.fmu.serializeFMUstate(inst.fmu.getFMUstate()))
    other = Fmu(model, name="other")
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    t = _last_successful_time(inst)
    for fmu in (inst, other):                                     # and both go on stepping normally
        fmu.fmu.doStep(t, H)
    assert inst.get("u" if model != "GlueDosingPlant" else "y") == other.get(
        "u" if model != "GlueDosingPlant" else "y")
    inst.free()
    other.free()


@pytest.mark.slow
@pytest.mark.parametrize("model", ["GlueDosingPlant", "HgoSmcDsc"])
def test_a_normal_step_starts_at_the_importers_communication_point(model):
    """The fix leaves every ordinary step where it was: an importer that counts t_n = n h steps from its own
    t_n, also where the FMU's time (t_{n-1} + h) lies a rounding error above it, and the FMU's time after the
    step is t_n + h exactly, not the FMU's time + h."""
    inst = Fmu(model).init()
    h = 0.1
    below = 0
    for n in range(200):
        before = _last_successful_time(inst)
        below += n * h < before                      # the importer's point a rounding error below the FMU's time
        inst.fmu.doStep(n * h, h)
        assert _last_successful_time(inst) == n * h + h
    assert below > 10                                # the case the test is about did happen
    inst.free()
