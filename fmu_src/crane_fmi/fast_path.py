"""The Python side of the shim's fast path: TruckCrane's steps without a call into Python.

Under pythonfmu, each fmi2 call of a step goes C++ -> Python -> ctypes -> the native
step. On Linux the FMU's C shim (``shim_src/fast_path.c``) can run those steps itself:
after every step the slave completed, and after its initialization, :class:`FastPath`
hands the shim the slave's value array, the native stepper's buffers and the scalars
a step moves. The shim then answers fmi2SetReal of inputs in range, fmi2GetReal,
fmi2GetBoolean and fmi2DoStep with the same checks (``crane_check_step`` of the
native library, with the slave's time tolerance) and the same ``crane_advance`` call
on the same buffers (the results are the same bits), and hands everything else --
each call it does not answer, each step in which Python has something to do -- back
to the slave, calling :meth:`FastPath.sync` first.

Set ``TRUCK_CRANE_FAST_PATH=0`` in the host's environment to run every call through
Python (for comparisons; the results are the same).
"""
from __future__ import annotations

import ctypes
import os
import sys
import weakref

import numpy as np

ABI = 2                                    # FAST_PATH_ABI in fast_path.h
_MAX_BOX = _MAX_STOPS = 4
_d, _i, _p = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
#: fast_sync_fn: (slave time, simulator time, tipped, steps run in C)
SYNC = ctypes.CFUNCTYPE(None, _d, _d, _i, ctypes.c_long)


class _Spec(ctypes.Structure):
    """ctypes twin of ``FastPathSpec`` (fast_path.h)."""
    _fields_ = [("abi", _i), ("size", _i), ("values", _p), ("n_values", _i), ("is_input", _p),
                ("lower", _p), ("upper", _p), ("input_first", _i), ("n_inputs", _i),
                ("output_first", _i), ("n_outputs", _i), ("model", _p), ("x", _p), ("u", _p),
                ("out", _p), ("info", _p), ("nx", _i), ("info_size", _i), ("advance", _p),
                ("check", _p), ("sub_step", _d), ("tipped", _i), ("time", _d), ("sim_time", _d),
                ("n_box", _i), ("box_index", _i * _MAX_BOX), ("box_lo", _d * _MAX_BOX),
                ("box_hi", _d * _MAX_BOX), ("n_stops", _i), ("stop_index", _i * _MAX_STOPS),
                ("stop_lo", _d * _MAX_STOPS), ("stop_hi", _d * _MAX_STOPS), ("sync", SYNC)]


def _shim_function(resources: str | None, model_identifier: str, symbol: str):
    """The address of ``symbol`` in this FMU's shim as loaded by the host, or None (no
    shim, pythonfmu's own library, the host loaded the binary from elsewhere).

    The library is looked up with RTLD_NOLOAD (Linux: never loaded a second time) and
    the reference that takes is given back at once: the host's own keeps it loaded while
    it calls the FMU, and its unloading must not wait for ours. On Windows LoadLibrary of
    the loaded DLL's path takes a reference to it (a copy elsewhere is another module,
    whose functions answer NULL: nothing of it is in use)."""
    if not resources:
        return None
    if sys.platform.startswith("linux"):
        folder, suffix, mode = "linux64", ".so", os.RTLD_NOLOAD | os.RTLD_NOW
    elif sys.platform == "win32":
        folder, suffix, mode = "win64", ".dll", 0
    else:
        return None
    path = os.path.join(os.path.dirname(os.path.abspath(resources)), "binaries", folder,
                        model_identifier + suffix)
    try:
        lib = ctypes.CDLL(path, mode=mode)
    except OSError:
        return None
    try:
        return ctypes.cast(getattr(lib, symbol), _p).value
    except AttributeError:                 # pythonfmu's own library, or an older shim
        return None
    finally:
        import _ctypes
        (_ctypes.FreeLibrary if sys.platform == "win32" else _ctypes.dlclose)(lib._handle)


def shim_attach_function(resources: str | None, model_identifier: str):
    """The attach function of this FMU's shim as loaded by the host, or None (not
    Linux, fast path switched off, no shim, the host loaded the binary from elsewhere)."""
    if not sys.platform.startswith("linux") or os.environ.get("TRUCK_CRANE_FAST_PATH") == "0":
        return None
    address = _shim_function(resources, model_identifier, "truck_crane_fast_path_attach")
    return ctypes.CFUNCTYPE(_i, _p)(address) if address else None


class SlaveStatus(ctypes.Structure):
    """ctypes twin of the shim's ``SlaveStatus`` (fmi2_shim.c): the slave's time and
    failed state, which the shim answers fmi2LastSuccessfulTime and fmi2Terminated from
    (and, written by the shim, whether pythonfmu passes the slave's messages on at all)
    (pythonfmu's wrapper answers them from its own bookkeeping: the host's requested
    time after a refused step, NaN before the first step, stale after fmi2Reset and
    fmi2SetFMUstate)."""
    _fields_ = [("time", _d), ("failed", _i), ("logging", _i)]   # logging: the shim's


def shim_slave_status(resources: str | None, model_identifier: str):
    """The shim's SlaveStatus of the instance whose slave is being constructed (call
    from the slave's ``__init__``, which runs in fmi2Instantiate or fmi2Reset), or None
    (no shim that asks for it). The shim owns it: it outlives the slave."""
    address = _shim_function(resources, model_identifier, "crane_shim_slave_status")
    if not address:
        return None
    cell = ctypes.CFUNCTYPE(_p, _i)(address)(ctypes.sizeof(SlaveStatus))
    return SlaveStatus.from_address(cell) if cell else None


class FastPath:
    """Offers a TruckCrane slave's steps to its shim.

    Parameters
    ----------
    slave : the TruckCrane slave (``values``, ``simulator``, ``time``, ``log``)
    attach : the shim's attach function (:func:`shim_attach_function`)
    inputs, outputs : slices of ``slave.values`` that the simulator's inputs and
        outputs are
    """

    def __init__(self, slave, attach, inputs: slice, outputs: slice):
        # weakly: the slave holds this object, and pythonfmu's release of the slave
        # should free both at once (not at a later garbage collection)
        self._slave, self._attach = weakref.ref(slave), attach
        self.steps = 0                       # steps the shim ran, all told
        v = slave.values
        self._is_input = np.ascontiguousarray(slave._is_input, dtype=np.uint8)
        self._lower = np.ascontiguousarray(slave._lower_finite, dtype=np.float64)
        self._upper = np.ascontiguousarray(slave._upper_finite, dtype=np.float64)
        spec = _Spec(abi=ABI, size=ctypes.sizeof(_Spec), values=v.ctypes.data, n_values=v.size,
                     is_input=self._is_input.ctypes.data, lower=self._lower.ctypes.data,
                     upper=self._upper.ctypes.data, input_first=inputs.start,
                     n_inputs=inputs.stop - inputs.start, output_first=outputs.start,
                     n_outputs=outputs.stop - outputs.start)
        self._sync = SYNC(self.sync)         # referenced here: the shim calls it
        spec.sync = self._sync
        self._spec, self._values, self._simulator = spec, v, None

    def offer(self) -> bool:
        """Attach (call only from the slave's fmi2DoStep or fmi2ExitInitializationMode,
        once it succeeded); False if the simulator's next step needs Python."""
        slave = self._slave()
        sim = getattr(slave, "simulator", None)
        if sim is None or slave.values is not self._values:
            return False
        b = sim.native_step_binding()
        if b is None:
            return False
        s = self._spec
        if sim is not self._simulator:       # pointers change with the simulator only
            s.model, s.x, s.u, s.out, s.info = b["model"], b["x"], b["u"], b["out"], b["info"]
            s.nx, s.info_size, s.advance, s.check = b["nx"], b["info_size"], b["advance"], b["check"]
            self._simulator = sim
        box, stops = b["damping_box"], b["stops"]
        if len(box) > _MAX_BOX or len(stops) > _MAX_STOPS:
            return False
        s.sub_step, s.tipped, s.time, s.sim_time = b["sub_step"], int(b["tipped"]), slave.time, b["t"]
        s.n_box, s.n_stops = len(box), len(stops)
        for k, (i, lo, hi) in enumerate(box):
            s.box_index[k], s.box_lo[k], s.box_hi[k] = i, lo, hi
        for k, (i, lo, hi) in enumerate(stops):
            s.stop_index[k], s.stop_lo[k], s.stop_hi[k] = i, lo, hi
        return bool(self._attach(ctypes.addressof(s)))

    def sync(self, time: float, sim_time: float, tipped: int, n_steps: int) -> None:
        """The shim hands the instance back after ``n_steps`` steps it ran."""
        slave = self._slave()
        if slave is None:                   # cannot be: the shim drops the spec before the slave goes
            return
        try:
            slave.time = time
            slave.simulator.resume_after_native_steps(sim_time, bool(tipped))
            # counted, not logged: pythonfmu 0.7.0 passes the slave's messages on after its
            # calls into Python only, and one still queued at fmi2FreeInstance goes to a
            # logger it has destroyed already (a crash)
            self.steps += n_steps
        except BaseException as exc:        # a ctypes callback: nothing may propagate
            slave.report_error(f"taking over from the shim's fast path failed: {type(exc).__name__}: {exc}")
