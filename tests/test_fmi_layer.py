"""FMI 2.0 conformance of the shared layer, exercised through every FMU built from it."""
import ctypes
import math
import subprocess
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmuutil import MODELS, Fmu, expect_error, fmu_path



@pytest.mark.parametrize("model", MODELS)
def test_validate_fmu_reports_no_problems(model):
    assert validate_fmu(str(fmu_path(model))) == []


@pytest.mark.parametrize("model", MODELS)
def test_archive_layout_and_model_description(model):
    with zipfile.ZipFile(fmu_path(model)) as z:
        names = set(z.namelist())
    assert {"modelDescription.xml", f"binaries/linux64/{model}.so", "documentation/index.html"} <= names
    assert any(n.startswith("sources/") and n.endswith(".c") for n in names)
    md = read_model_description(str(fmu_path(model)))
    assert md.guid and md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.modelExchange is not None
    assert md.defaultExperiment.stopTime and md.defaultExperiment.stepSize
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit, v.name


@pytest.mark.parametrize("model", MODELS)
def test_only_fmi2_symbols_are_exported(model):
    so = fmu_path(model).parents[1] / model / "linux64" / f"{model}.so"
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True)
    symbols = [line.split()[-1] for line in out.stdout.splitlines() if line.strip()]
    assert symbols and all(s.startswith("fmi2") for s in symbols), symbols


@pytest.mark.parametrize("model", MODELS)
def test_value_references_in_xml_match_the_binary(model):
    """Every start value the XML declares is what the binary reports under that value reference."""
    inst = Fmu(model)
    inst.fmu.setupExperiment()
    inst.fmu.enterInitializationMode()
    for v in inst.md.modelVariables:
        if v.start is not None:
            expected = {"Real": float, "Integer": int, "Boolean": lambda s: s in (True, "true", "1")}[v.type](v.start)
            assert inst.get(v.name) == expected, v.name
    inst.free()


def test_guid_mismatch_is_refused_with_a_message():
    inst = Fmu("GlueDosingPlant")
    inst.fmu.guid = "{00000000-0000-0000-0000-000000000000}"
    with pytest.raises(Exception, match="instantiate"):
        inst.fmu.instantiate(callbacks=inst._cb, loggingOn=True)
    assert any("GUID" in m for m in inst.errors())


@pytest.mark.parametrize("call, words", [
    (lambda f: f.fmu.doStep(0.0, 0.1), ["fmi2DoStep", "instantiated"]),
    (lambda f: f.fmu.exitInitializationMode(), ["fmi2ExitInitializationMode", "instantiated"]),
    (lambda f: f.fmu.getReal([0]), ["fmi2GetReal", "instantiated"]),
    (lambda f: f.fmu.terminate(), ["fmi2Terminate"]),
    (lambda f: f.raw("fmi2GetDerivatives", (ctypes.c_double * 3)(), ctypes.c_size_t(3)), ["Model Exchange"]),
])
def test_wrong_call_order_returns_error_and_logs(call, words):
    inst = Fmu("GlueDosingPlant")
    expect_error(inst, lambda: call(inst), *words)
    inst.free()


def test_calls_after_initialization_that_the_standard_forbids():
    inst = Fmu("GlueDosingPlant").init()
    expect_error(inst, lambda: inst.fmu.setupExperiment(), "fmi2SetupExperiment", "stepComplete")
    inst.fmu.reset()
    inst.init()
    expect_error(inst, lambda: inst.set(T_v=2.0), "T_v", "cannot be set")
    inst.fmu.reset()
    inst.init()
    expect_error(inst, lambda: inst.set(y=1.0), "y", "cannot be set")
    inst.free()


def test_after_an_error_only_reset_or_free_help():
    inst = Fmu("GlueDosingPlant").init()
    expect_error(inst, lambda: inst.fmu.doStep(0.0, -1.0), "communicationStepSize")
    expect_error(inst, lambda: inst.fmu.doStep(0.0, 0.1), "error")
    assert inst.get("y") == 0.0                      # getters still work in the error state
    inst.fmu.reset()
    inst.init()
    inst.fmu.doStep(0.0, 0.1)
    inst.free()


@pytest.mark.parametrize("param, value, word", [
    ("T_v", 0.0, "T_v"), ("T_d", -1.0, "T_d"), ("T_b", math.nan, "T_b"), ("solver_step", 0.0, "solver_step"),
    ("noise_sd", -0.1, "noise_sd"), ("dead_time", math.inf, "dead_time"), ("disturbance", 7, "disturbance"),
])
def test_invalid_parameters_are_refused_by_name(param, value, word):
    inst = Fmu("GlueDosingPlant")
    expect_error(inst, lambda: inst.set(**{param: value}), word)
    declared = inst.vars[param].start
    assert inst.get(param) == (int(declared) if inst.vars[param].type == "Integer" else float(declared))
    inst.free()


@pytest.mark.parametrize("params, word", [
    ({"K_v": 0.0}, "K_v"), ({"K_b": 0.0}, "K_b"),
    ({"limit_range": True, "f_min": 10.0, "f_max": 5.0}, "f_min"),
])
def test_inconsistent_parameters_are_refused_at_initialization(params, word):
    inst = Fmu("GlueDosingPlant")
    inst.fmu.setupExperiment()
    inst.set(**params)
    inst.fmu.enterInitializationMode()
    expect_error(inst, inst.fmu.exitInitializationMode, word)
    inst.free()


def test_a_refused_set_changes_nothing():
    inst = Fmu("GlueDosingPlant")
    inst.fmu.setupExperiment()
    inst.fmu.enterInitializationMode()
    t_v = inst.get("T_v")
    expect_error(inst, lambda: inst.fmu.setReal([inst.vr("T_v"), inst.vr("T_d")], [2.0, -1.0]), "T_d")
    assert inst.get("T_v") == t_v
    inst.free()


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_are_refused(value):
    inst = Fmu("GlueDosingPlant").init()
    inst.set(u=1.0)
    expect_error(inst, lambda: inst.set(u=value), "u", "finite")
    assert inst.get("u") == 1.0
    inst.free()


@pytest.mark.parametrize("h", [math.nan, math.inf, 0.0, -1.0, 1e300, 1e5])
def test_bad_step_sizes_are_refused_immediately(h):
    inst = Fmu("GlueDosingPlant").init()
    expect_error(inst, lambda: inst.fmu.doStep(0.0, h), "fmi2DoStep")
    inst.free()


def test_mismatched_communication_point_is_an_error():
    inst = Fmu("GlueDosingPlant").init()
    inst.fmu.doStep(0.0, 0.1)
    expect_error(inst, lambda: inst.fmu.doStep(0.2, 0.1), "currentCommunicationPoint")
    inst.free()


def test_unknown_value_reference_and_wrong_type_are_errors():
    inst = Fmu("GlueDosingPlant").init()
    expect_error(inst, lambda: inst.fmu.getReal([10_000]), "10000")
    inst.fmu.reset()
    inst.init()
    expect_error(inst, lambda: inst.fmu.getInteger([inst.vr("T_v")]), "Integer")
    inst.free()


def test_model_exchange_refuses_dead_time():
    inst = Fmu("GlueDosingPlant", kind="ME")
    inst.fmu.setupExperiment()
    inst.set(dead_time=2.65)
    inst.fmu.enterInitializationMode()
    expect_error(inst, inst.fmu.exitInitializationMode, "dead_time", "Co-Simulation")
    inst.free()


def _events_of_one_cycle(logging_on: bool, categories: list[str] | None) -> list[str]:
    """Categories of the OK-status messages logged through initialization, a step and terminate."""
    inst = Fmu("GlueDosingPlant", logging_on=False)
    if categories is not None:
        inst.fmu.setDebugLogging(logging_on, categories)
    before = len(inst.log)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.fmu.exitInitializationMode()
    inst.fmu.doStep(0.0, 0.01)
    inst.fmu.terminate()
    cats = [c for (s, _), c in zip(inst.log[before:], inst.categories[before:]) if s == 0]
    inst.free()
    return cats


def test_debug_logging_categories():
    """Events reach the logger only with debug logging on and their category enabled; unknown categories are
    refused by name; errors are logged whatever the mask."""
    inst = Fmu("GlueDosingPlant", logging_on=False)
    expect_error(inst, lambda: inst.fmu.setDebugLogging(True, ["noSuchCategory"]), "noSuchCategory")
    inst.free()
    on = _events_of_one_cycle(True, ["logEvents"])
    assert len(on) >= 3 and set(on) == {"logEvents"}          # enter/exit initialization, terminate
    assert _events_of_one_cycle(True, ["logAll"]) == on
    assert _events_of_one_cycle(True, []) == on               # no categories: all of them
    assert _events_of_one_cycle(True, ["logStatusWarning"]) == []
    assert _events_of_one_cycle(False, ["logEvents"]) == []
    assert _events_of_one_cycle(False, None) == []
    inst = Fmu("GlueDosingPlant", logging_on=False)
    inst.fmu.setDebugLogging(True, ["logStatusWarning"])
    expect_error(inst, lambda: inst.fmu.doStep(0.0, 0.01), "illegal call sequence")   # still logged


def test_a_non_finite_step_is_logged_under_its_own_category():
    """A step whose result is not finite is refused with the category logNonFinite, so an importer tells a
    diverging model from a refused call without reading the message (the harness does)."""
    inst = Fmu("GlueDosingPlant").init(K_v=1e6, K_d=1e6)
    inst.set(u=1e300)                        # legal input; K_v u K_d overflows the double range in one step
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 1.0)
    assert inst.last_error_category() == "logNonFinite", inst.log[-1]
    assert "non-finite" in inst.last_error()
    inst.free()


def _steps(inst, t0, n, h, u=98.0):
    ys = []
    for k in range(n):
        inst.set(u=u)
        inst.fmu.doStep(t0 + k * h, h)
        ys.append((inst.get("y"), inst.get("y_meas"), inst.get("x3")))
    return ys


def test_two_instances_are_independent():
    a, b = Fmu("GlueDosingPlant", name="a").init(), Fmu("GlueDosingPlant", name="b").init(dead_time=0.3)
    ya, yb = [], []
    for k in range(200):
        ya += _steps(a, k * 0.01, 1, 0.01, u=50.0)
        yb += _steps(b, k * 0.01, 1, 0.01, u=-20.0)
    a.free(); b.free()
    alone_a = Fmu("GlueDosingPlant").init()
    alone_b = Fmu("GlueDosingPlant").init(dead_time=0.3)
    assert ya == _steps(alone_a, 0.0, 200, 0.01, u=50.0)
    assert yb == _steps(alone_b, 0.0, 200, 0.01, u=-20.0)


def test_fmu_state_get_set_and_serialize_continue_bit_identically():
    params = dict(dead_time=0.5, noise_sd=0.01, disturbance=2)
    inst = Fmu("GlueDosingPlant").init(**params)
    _steps(inst, 0.0, 100, 0.01)
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    first = _steps(inst, 1.0, 100, 0.01)
    inst.fmu.setFMUstate(state)
    assert _steps(inst, 1.0, 100, 0.01) == first
    inst.fmu.freeFMUstate(state)
    other = Fmu("GlueDosingPlant", name="other")          # fresh instance, never initialized
    restored = other.fmu.deSerializeFMUstate(blob)
    other.fmu.setFMUstate(restored)
    assert _steps(other, 1.0, 100, 0.01) == first
    other.fmu.freeFMUstate(restored)
    other.free(); inst.free()


def test_corrupt_serialized_state_is_refused():
    inst = Fmu("GlueDosingPlant").init()
    blob = bytearray(inst.fmu.serializeFMUstate(inst.fmu.getFMUstate()))
    blob[0] ^= 0xFF
    expect_error(inst, lambda: inst.fmu.deSerializeFMUstate(bytes(blob)), "FMU state")
    inst.free()


def test_time_is_start_plus_n_h_and_last_successful_time():
    inst = Fmu("GlueDosingPlant").init(start=1.5)
    h = 0.1
    for n in range(50):
        inst.fmu.doStep(1.5 + n * h, h)
    assert inst.fmu.getRealStatus(2) == 1.5 + 50 * h     # fmi2LastSuccessfulTime
    inst.free()


@pytest.mark.parametrize("model", MODELS)
def test_every_variable_is_documented(model):
    """Each variable appears in docs/models.md in backticks (`name`), or within a range like `xhat1..3`."""
    import re
    readme = (fmu_path(model).parents[2] / "docs" / "models.md").read_text()
    ranges = {f"{stem}{i}" for stem, a, b in re.findall(r"`(\w*?)(\d)\.\.(\d)`", readme)
              for i in range(int(a), int(b) + 1)}
    missing = [v.name for v in read_model_description(str(fmu_path(model))).modelVariables
               if not v.name.startswith("der(") and f"`{v.name}`" not in readme and v.name not in ranges]
    assert not missing, missing


def test_log_messages_reach_the_logger_of_their_own_instance():
    """Each instance keeps its own logger, also while others come and go (regression: fmpy's logger proxy
    has one global target, which sent messages to the newest instance and crashed once it was freed)."""
    a = Fmu("GlueDosingPlant", name="a").init()
    for _ in range(3):
        Fmu("GlueDosingPlant", name="tmp").free()        # newer instances, registered after a, then freed
    import gc
    gc.collect()
    expect_error(a, lambda: a.fmu.doStep(0.0, -1.0), "communicationStepSize")
    assert any("communicationStepSize" in m for m in a.errors())
    a.free()
