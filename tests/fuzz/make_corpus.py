"""Write the seed corpus of the libFuzzer harness (tests/fuzz/fmi_libfuzzer.c) to tests/fuzz/corpus/<model>/.

Each seed is a short, meaningful call sequence in the harness's byte encoding (op byte: bit 7 = slot,
low nibble = operation); libFuzzer mutates from there. Run `python tests/fuzz/make_corpus.py` after
changing the encoding or a model's variables (`make fmus` first: the model seeds index its variable table;
tests/test_fuzz_corpus.py fails when the files are not what this script writes).
"""
from __future__ import annotations

import struct
import xml.etree.ElementTree as ET
from pathlib import Path

MODELS = ["GlueDosingPlant", "HgoSmcDsc", "BacksteppingSmc", "Pid"]
CORPUS = Path(__file__).resolve().parent / "corpus"
BUILD = Path(__file__).resolve().parents[2] / "build"

# operation nibbles (fmi_libfuzzer.c, LLVMFuzzerTestOneInput)
LIFECYCLE, SET, GET, STEP, ME, STATE, MISC, INIT, RESET = 0, 1, 3, 4, 7, 9, 11, 12, 13


def instantiate(me: bool = False, slot: int = 0) -> bytes:
    """fmi2Instantiate (CS, or ME) into an empty slot."""
    return bytes([slot << 7, 1 if me else 0])


def init(slot: int = 0) -> bytes:
    """setup + enter + exit initialization at t = 0."""
    return bytes([slot << 7 | INIT, 0])


def step(n: int, size_index: int = 1, slot: int = 0) -> bytes:
    """n doSteps of the size_index-th step size, at the FMU time."""
    return bytes([slot << 7 | STEP, size_index, 1]) * n


def get_all(slot: int = 0) -> bytes:
    """fmi2GetReal of every Real variable."""
    return bytes([slot << 7 | GET, 3])


def set_real(vr_byte: int, value: float, slot: int = 0) -> bytes:
    """fmi2SetReal of one variable (the vr_byte-th Real) to a raw double."""
    return bytes([slot << 7 | SET, 0, 1, vr_byte, 1]) + struct.pack("<d", value) + bytes([0, 0])


def state(op: int, k: int = 0, slot: int = 0) -> bytes:
    """FMU-state operation op (0 get, 1 set, 2 free, 3 serialize) on state k."""
    return bytes([slot << 7 | STATE, k, op])


def serialize_flip(at: int, mask: int, reseal: int, k: int = 0, slot: int = 0) -> bytes:
    """Serialize state k, xor byte `at` with mask (re-hashed if reseal), deserialize."""
    return state(3, k, slot) + bytes([0, 1, reseal]) + struct.pack("<H", at) + bytes([0, mask, 0, 1])


def me(sel: int, *extra: int, slot: int = 0) -> bytes:
    """Model Exchange call number sel with its argument bytes."""
    return bytes([slot << 7 | ME, 1, sel, *extra])


SEEDS = {
    "cs_life": instantiate() + init() + step(5) + get_all() + bytes([LIFECYCLE, 3]) + bytes([RESET, 0]),
    "cs_state": instantiate() + init() + step(3) + state(0) + step(2) + state(1) + get_all(),
    "cs_serialize_flip": instantiate() + init() + step(3) + state(0) + serialize_flip(100, 0x01, 0)
                         + serialize_flip(90, 0x80, 1) + get_all(),
    "cs_set_inputs": instantiate() + init() + set_real(0, 98.0) + step(4, 2) + set_real(1, float("nan"))
                     + get_all(),
    "cs_params_then_init": instantiate() + set_real(5, 0.0) + set_real(6, 1e300) + init() + get_all() + step(2),
    "me_life": instantiate(me=True) + init() + me(7) + me(2) + me(0, 1, 3) + me(1, 3, 0, 0x80, 3, 0, 0x80, 3, 0, 0x80) + me(2)
               + me(9, 1) + me(5) + me(6, 1),
    "two_slots": instantiate() + instantiate(me=True, slot=1) + init() + init(slot=1) + step(2) + me(7, slot=1)
                 + state(0) + state(0, slot=1) + serialize_flip(80, 0xFF, 1, slot=1) + state(1, 1, slot=1),
    # the plant's pipe (Reals 31 pipe_volume = 0.05 L, 28 dead_time, 5 x1 = 10 L/min, 1 u): the pipe history
    # is pruned within the steps, then states and serializations carry it
    "cs_pipe": instantiate() + set_real(31, 0.05) + set_real(28, 0.02) + set_real(5, 10.0) + set_real(1, 98.0)
               + init() + step(4, 3) + state(0) + step(2, 3) + state(1) + serialize_flip(400, 0x01, 1) + get_all(),
    "big_start": instantiate() + bytes([LIFECYCLE, 0, 0, 0, 0, 9, 0, 9, 0, 3]) + bytes([LIFECYCLE, 1])
                 + bytes([LIFECYCLE, 2]) + step(2) + get_all(),
}


def set_value(kind: int, index: int, value: float, slot: int = 0) -> bytes:
    """fmi2SetReal / SetInteger / SetBoolean (kind 0 / 1 / 2) of the index-th variable of that type (raw double;
    the Integer and Boolean calls take it truncated)."""
    return bytes([slot << 7 | SET, kind, 1, index, 1]) + struct.pack("<d", value) + bytes([0, 0])


# the minimum-time path with the delay and gain estimates and the robust path of issue 31 (the options of
# docs/robust-control.md, command 10) on a short time scale: an input may integrate only SUBSTEP_BUDGET (100)
# solver steps (fmi_libfuzzer.c), so the delay is 0.2 s, the fit windows 0.2 s and the solver step 10 ms.
# yd = 10, the response in transit (the governor predicts and brakes), a measured flow that moves (the
# estimator times it, fits and refits the gain), states and a serialization mid-plan
ADAPTIVE = {"predictor": 1, "dead_time": 0.2, "delay_estimation": 1, "gain_estimation": 1, "gain_window": 0.2,
            "L_min": 0.1, "L_max": 0.5, "eso": 1, "alpha4": 0.3, "eps": 0.6, "trajectory": 1, "traj_u_max": 199.0,
            "traj_shape": 1, "tau2": 0.01, "tau3": 0.01, "limit_u": 1, "pred_tf": 0.5, "traj_robust": 1,
            "gain_refit": 0.2, "smooth_rescale": 1, "gain_max_fit": 1.05, "solver_step": 0.01}
KINDS = {"Real": 0, "Integer": 1, "Enumeration": 1, "Boolean": 2}


def model_seeds(model: str) -> dict[str, bytes]:
    """Seeds that need the model's variable table (read from its built FMI 2.0 modelDescription.xml: a value
    reference is the position in the table, and the harness picks the index-th variable of a type)."""
    md = BUILD / model / "modelDescription.xml"
    if not md.is_file():
        return {}
    index: dict[str, tuple[int, int]] = {}
    seen = {0: 0, 1: 0, 2: 0}
    variables = sorted(ET.parse(md).getroot().iter("ScalarVariable"), key=lambda v: int(v.get("valueReference")))
    for v in variables:
        kind = next(KINDS[c.tag] for c in v if c.tag in KINDS)
        index[v.get("name")] = (kind, seen[kind])
        seen[kind] += 1
    if not all(n in index for n in ("traj_robust", "yd", "y")):
        return {}
    y = index["y"]

    def run(params: dict) -> bytes:
        setup = b"".join(set_value(*index[n], float(x)) for n, x in params.items() if n in index)  # tau2/3: DSC
        return (instantiate() + setup + set_value(*index["yd"], 10.0) + init() + step(15, 2)
                + state(0) + set_value(*y, 0.2) + step(5, 2) + set_value(*y, 1.0) + step(10, 2) + set_value(*y, 3.0)
                + step(20, 2) + set_value(*y, 6.0) + step(20, 2) + state(0, 1) + state(1, 1) + get_all()
                + serialize_flip(300, 0x01, 1) + step(20, 2))
    # adaptive_sums: the refits on the first window's sums (refit_sums, refit_count; issue 31)
    return {"adaptive_box": run(ADAPTIVE), "adaptive_sums": run({**ADAPTIVE, "refit_sums": 1, "refit_count": 3})}


def seeds(model: str) -> dict[str, bytes]:
    """Every seed of a model by file name."""
    return {**SEEDS, **model_seeds(model)}


def main() -> None:
    """(Re)write every seed file of every model."""
    for model in MODELS:
        d = CORPUS / model
        d.mkdir(parents=True, exist_ok=True)
        for name, data in seeds(model).items():
            (d / name).write_bytes(data)
        print(f"{model}: {len(seeds(model))} seeds in {d}")


if __name__ == "__main__":
    main()
