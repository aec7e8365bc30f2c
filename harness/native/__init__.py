"""ctypes binding of the native stepping loop (harness/native/cosim_loop.c, built by `make fmus`).

The binding checks the library's ABI (version and struct sizes) before the first call and passes every
array with its length; a mismatch is a RuntimeError naming both sides, never a crash.
"""
from __future__ import annotations

import ctypes as C
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..isolation import record

if TYPE_CHECKING:
    from ..master import Wiring
    from ..scenario import Scenario

LIBRARY = Path(os.environ.get("HARNESS_NATIVE_LIB",
                              Path(__file__).resolve().parents[2] / "build" / "harness" / "libcosimloop.so"))
ABI_VERSION = 4
# value types of cosim_loop.c (COSIM_REAL ...) by FMI 2.0 type; a system with any other type (String, FMI 3.0)
# runs in the typed Python loop of harness/master.py
TYPES = {"Real": 0, "Integer": 1, "Enumeration": 1, "Boolean": 2}
_lib = None

# failure kinds and calls of CosimResult (cosim_loop.c)
OK, STATUS, NON_FINITE, BAD_ARGUMENT = 0, 1, 2, 3
CALLS = {0: "fmi2Set", 1: "fmi2Get", 2: "fmi2DoStep"}
WHERE = {0: "connection", 1: "source", 2: "record", 3: "doStep"}

_IP, _UP, _DP, _VP = C.POINTER(C.c_int), C.POINTER(C.c_uint), C.POINTER(C.c_double), C.POINTER(C.c_void_p)


class _Loop(C.Structure):
    _fields_ = [("abi_version", C.c_int), ("struct_size", C.c_size_t),
                ("n_fmus", C.c_int), ("comp", _VP), ("do_step", _VP), ("get_real", _VP), ("set_real", _VP),
                ("get_integer", _VP), ("set_integer", _VP), ("get_boolean", _VP), ("set_boolean", _VP),
                ("order", _IP), ("jacobi", C.c_int),
                ("n_conn", C.c_int), ("conn_src", _IP), ("conn_dst", _IP), ("conn_src_vr", _UP),
                ("conn_dst_vr", _UP), ("conn_src_type", _IP), ("conn_dst_type", _IP),
                ("n_src", C.c_int), ("src_dst", _IP), ("src_vr", _UP), ("src_type", _IP), ("src_values", _DP),
                ("src_rows", C.c_long),
                ("n_rec", C.c_int), ("rec_fmu", _IP), ("rec_vr", _UP), ("rec_type", _IP), ("every", C.c_long),
                ("rec_out", _DP), ("rec_rows", C.c_long), ("current", C.c_void_p)]


class _Result(C.Structure):
    _fields_ = [("kind", C.c_int), ("status", C.c_int), ("fmu", C.c_int), ("step", C.c_long), ("call", C.c_int),
                ("item", C.c_int), ("where", C.c_int)]


@dataclass
class Failure:
    """Why a chunk stopped: kind (STATUS, NON_FINITE, BAD_ARGUMENT), the FMU index, the communication point,
    the FMI call, and where (connection/source/record index `item`, or the doStep of the FMU)."""
    kind: int
    fmu: int
    step: int
    call: str
    where: str
    item: int = -1
    status: int = 0


def available() -> bool:
    """Is the native loop library built?"""
    return LIBRARY.is_file()


def load() -> C.CDLL:
    """The native loop library, loaded once and its ABI checked (RuntimeError on a mismatch)."""
    global _lib
    if _lib is None:
        lib = C.CDLL(str(LIBRARY))
        version, loop_size, result_size = C.c_int(), C.c_size_t(), C.c_size_t()
        lib.cosim_abi.restype = None
        lib.cosim_abi.argtypes = [_IP, C.POINTER(C.c_size_t), C.POINTER(C.c_size_t)]
        lib.cosim_abi(C.byref(version), C.byref(loop_size), C.byref(result_size))
        ours = (ABI_VERSION, C.sizeof(_Loop), C.sizeof(_Result))
        theirs = (version.value, loop_size.value, result_size.value)
        if ours != theirs:
            raise RuntimeError(f"{LIBRARY}: native loop ABI (version, loop size, result size) = {theirs}, the "
                               f"harness expects {ours}: rebuild it with `make fmus`")
        lib.cosim_run.restype = _Result
        lib.cosim_run.argtypes = [C.POINTER(_Loop), C.c_double, C.c_double, C.c_long, C.c_long, C.c_long]
        _lib = lib
    return _lib


def _current_call() -> int | None:
    """Address of the shared call record in a child process (harness.isolation.record), else NULL."""
    shared = record.active()
    return C.addressof(shared.rec) if shared is not None else None


def _array(ctype, values) -> C.Array:
    values = list(values)
    return (ctype * max(1, len(values)))(*values)


def _fn(dll: C.CDLL, name: str) -> int:
    return C.cast(getattr(dll, name), C.c_void_p).value


class Loop:
    """The native loop set up for one run; keeps every array it hands to C alive."""

    def __init__(self, w: "Wiring", sc: "Scenario", rec: np.ndarray):
        self.lib = load()
        if rec.dtype != np.float64 or not rec.flags.c_contiguous or rec.ndim != 2 or rec.shape[1] != len(w.rec):
            raise ValueError("the record buffer must be a C-contiguous float64 array of rows x recorded variables")
        self.rec = rec
        self._types = {"connection": w.conn_types, "source": w.source_types, "record": w.rec_types}
        fmus = [i.fmu for i in w.instances]
        keep = self._keep = {
            "comp": _array(C.c_void_p, [f.component for f in fmus]),
            "do_step": _array(C.c_void_p, [_fn(f.dll, "fmi2DoStep") for f in fmus]),
            "get_real": _array(C.c_void_p, [_fn(f.dll, "fmi2GetReal") for f in fmus]),
            "set_real": _array(C.c_void_p, [_fn(f.dll, "fmi2SetReal") for f in fmus]),
            "get_integer": _array(C.c_void_p, [_fn(f.dll, "fmi2GetInteger") for f in fmus]),
            "set_integer": _array(C.c_void_p, [_fn(f.dll, "fmi2SetInteger") for f in fmus]),
            "get_boolean": _array(C.c_void_p, [_fn(f.dll, "fmi2GetBoolean") for f in fmus]),
            "set_boolean": _array(C.c_void_p, [_fn(f.dll, "fmi2SetBoolean") for f in fmus]),
            "order": _array(C.c_int, range(len(fmus))),
            "conn_src": _array(C.c_int, [c[0] for c in w.conns]),
            "conn_src_vr": _array(C.c_uint, [c[1] for c in w.conns]),
            "conn_dst": _array(C.c_int, [c[2] for c in w.conns]),
            "conn_dst_vr": _array(C.c_uint, [c[3] for c in w.conns]),
            "conn_src_type": _array(C.c_int, [TYPES[t[0]] for t in w.conn_types]),
            "conn_dst_type": _array(C.c_int, [TYPES[t[1]] for t in w.conn_types]),
            "src_type": _array(C.c_int, [TYPES[t] for t in w.source_types]),
            "rec_type": _array(C.c_int, [TYPES[t] for t in w.rec_types]),
            "src_dst": _array(C.c_int, [s[0] for s in w.sources]),
            "src_vr": _array(C.c_uint, [s[1] for s in w.sources]),
            "rec_fmu": _array(C.c_int, [r[0] for r in w.rec]),
            "rec_vr": _array(C.c_uint, [r[1] for r in w.rec]),
        }
        self.s = _Loop(abi_version=ABI_VERSION, struct_size=C.sizeof(_Loop), n_fmus=len(fmus),
                       jacobi=int(sc.coupling == "jacobi"), n_conn=len(w.conns), n_src=len(w.sources),
                       n_rec=len(w.rec), every=sc.record_every, rec_out=rec.ctypes.data_as(_DP),
                       rec_rows=rec.shape[0], current=_current_call(), **keep)

    def run(self, t0: float, h: float, n_first: int, n_steps: int, src_values: np.ndarray,
            final_row: int) -> Failure | None:
        """Advance a chunk; None on success, else the Failure."""
        src = np.ascontiguousarray(src_values, dtype=np.float64)
        self.s.src_values = src.ctypes.data_as(_DP)
        self.s.src_rows = src.shape[0] if src.ndim == 2 and src.shape[1] > 0 else 0
        if self.s.current:
            record.stepping()
        r = self.lib.cosim_run(C.byref(self.s), t0, h, n_first, n_steps, final_row)
        if r.kind == OK:
            return None
        if r.kind == BAD_ARGUMENT:
            raise RuntimeError(f"native loop refused the chunk (points {n_first}..{n_first + n_steps}): array "
                               "sizes do not match")
        where = WHERE.get(r.where, "?")
        return Failure(r.kind, r.fmu, r.step, self._call_name(r.call, where, r.item), where, r.item, r.status)

    def _call_name(self, call: int, where: str, item: int) -> str:
        """'fmi2GetInteger', 'fmi2SetReal', 'fmi2DoStep' ... of a failed call (its item's type)."""
        name = CALLS.get(call, "an FMI call")
        if call not in (0, 1) or where not in self._types or not 0 <= item < len(self._types[where]):
            return name
        t = self._types[where][item]
        if where == "connection":
            t = t[0] if call == 1 else t[1]
        return name + ("Integer" if t == "Enumeration" else t)
