"""Base mixin that turns a :class:`~crane_fmi.variables.VariableTable` into a pythonfmu slave.

Use it as ``class MyFmu(TableSlave, Fmi2Slave)`` with a class attribute
``variable_table``.  All variable values live in one float64 array,
``self.values``, indexed by value reference; ``get_real``/``set_real`` and
friends read and write that array directly (no per-variable getter in the hot
path).

Error handling
--------------
pythonfmu 0.7.0's C wrapper turns *any* Python exception into ``fmi2Fatal``
and releases the Python slave object while keeping dangling pointers to it
(``handle_py_exception`` in ``PySlaveInstance.cpp``); the next call on the
instance, even ``fmi2FreeInstance``, then crashes the host.  No Python return
value maps to ``fmi2Error``: ``do_step`` returning ``False`` gives
``fmi2Discard`` with ``fmi2GetBooleanStatus(fmi2Terminated) = true``; every
other call gives ``fmi2OK``.  Therefore every method the C wrapper calls catches
everything: it logs the cause with ``Fmi2Status.error`` (forwarded to the
host's logger), answers with values of the type and number the wrapper reads,
and enters the *failed* state, FMI's meaning of ``fmi2Error`` ("the simulation
cannot be continued with this instance"); every later ``do_step`` returns
``False`` (``fmi2Discard``, terminated) and names the first cause.

Life cycle: fixed parameters are refused once initialization is over, a step
must start where the last one ended, and nothing but getting values is accepted
after ``fmi2Terminate``.  FMU states are :mod:`crane_fmi.fmu_state` records.
"""
from __future__ import annotations

import importlib
import importlib.util
import math
import operator
import sys
from typing import Any, ClassVar, Dict, Optional


def _import_pythonfmu_slave_side() -> None:
    """Import pythonfmu's slave modules without its package ``__init__``, which imports
    the FMU builder (argparse, logging, xml.dom: about 8 ms of a fresh host process's
    instantiation). pythonfmu's C wrapper needs no more: it runs the slave script and
    takes the class whose ``__mro__`` has a ``Fmi2Slave``. The package module stands in
    ``sys.modules`` as itself, and the first use of a name it does not have yet (e.g.
    ``pythonfmu.FmuBuilder``) runs its own ``__init__`` in it then."""
    if "pythonfmu" in sys.modules:
        return
    spec = importlib.util.find_spec("pythonfmu")
    if spec is None or spec.loader is None or spec.submodule_search_locations is None:
        return
    package = importlib.util.module_from_spec(spec)

    def __getattr__(name):
        del package.__dict__["__getattr__"]
        spec.loader.exec_module(package)      # pythonfmu/__init__.py, as an import would
        return getattr(package, name)

    package.__getattr__ = __getattr__
    sys.modules["pythonfmu"] = package
    try:
        importlib.import_module("pythonfmu.fmi2slave")
    except BaseException:
        del sys.modules["pythonfmu"]
        raise


_import_pythonfmu_slave_side()

import numpy as np  # noqa: E402  (after pythonfmu's package stand-in)
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability  # noqa: E402
from pythonfmu.variables import Boolean, Integer, Real  # noqa: E402
from pythonfmu.default_experiment import DefaultExperiment  # noqa: E402

from . import fmu_state  # noqa: E402
from .fast_path import shim_slave_status  # noqa: E402
from .variables import VariableTable  # noqa: E402

_le = operator.le
#: a step must start where the last one ended, |t - t_last| <= this * max(1, |t_last|):
#: generated from truck_crane/layout.py (python -m truck_crane.derivation.layout_headers),
#: the tolerance of crane_check_step (the Python FMUs bundle no truck_crane to read it from)
STEP_TIME_TOLERANCE = 1e-09
_TYPE_CLASSES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_TYPE_CODES = {"Real": 0, "Integer": 1, "Boolean": 2}


def _index_key(idx: np.ndarray):
    """A slice for an ascending contiguous run of indices (cheaper to index with), else
    the index array itself."""
    if idx.size and idx[-1] - idx[0] == idx.size - 1 and (idx.size == 1 or np.all(np.diff(idx) == 1)):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


def _unused_getter():  # pythonfmu needs a getter object; values are served from arrays
    raise RuntimeError("TableSlave serves values through get_real/get_integer/get_boolean")


def _unused_setter(value):
    raise RuntimeError("TableSlave stores values through set_real/set_integer/set_boolean")


class TableSlave:
    """Mixin serving the variables of ``variable_table`` from a numpy array.

    Subclasses define ``variable_table`` and override :meth:`initialize_model`,
    :meth:`advance` and, if they keep state outside ``self.values``,
    :meth:`get_model_state` / :meth:`set_model_state`.

    Attributes
    ----------
    values : numpy.ndarray
        Current value of every variable, by value reference (Booleans as 0/1).
    failed : bool
        True once an error was reported; ``do_step`` then returns ``False``.
    """

    variable_table: ClassVar[VariableTable]
    #: (start, stop, step) written as DefaultExperiment
    default_experiment_values: ClassVar[tuple] = (0.0, 10.0, 1e-3)
    #: why this FMU must not run (its bundled code is missing), refused at initialization
    bundle_problem: ClassVar[str] = ""
    #: the slave module's crane_fmi.bundle_guard.BundleGuard (None outside an FMU):
    #: checks each initialization's own extraction (pythonfmu reuses a cached class)
    bundle_guard: ClassVar = None

    #: the shim's SlaveStatus (crane_fmi.fast_path): ``time`` and ``failed`` are kept there
    #: too, for the shim's fmi2LastSuccessfulTime and fmi2Terminated; None without a shim
    _status = None
    _time = 0.0
    _failed = False

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        try:
            self._status = shim_slave_status(getattr(self, "resources", None), type(self).__name__)
        except BaseException:   # never let anything reach the C wrapper: pythonfmu's answers then
            self._status = None
        table = self.variable_table
        start, stop, step = self.default_experiment_values
        self.default_experiment = DefaultExperiment(start_time=start, stop_time=stop, step_size=step)
        self.values = np.array([float(v.start) for v in table], dtype=float)
        codes = np.array([_TYPE_CODES[v.type] for v in table], dtype=int)
        settable = np.array([v.causality in ("input", "parameter") for v in table])
        self._gettable = {t: codes == c for t, c in _TYPE_CODES.items()}
        self._settable = {t: (codes == c) & settable for t, c in _TYPE_CODES.items()}
        self._fixed = np.array([v.causality == "parameter" and v.variability == "fixed" for v in table])
        self._parameter_idx = np.flatnonzero([v.causality == "parameter" for v in table])
        self._is_input = np.array([v.causality == "input" for v in table], dtype=bool)
        self._lower = np.array([-np.inf if v.min is None else v.min for v in table])
        self._upper = np.array([np.inf if v.max is None else v.max for v in table])
        # finite stand-ins for the bounds: one comparison pair then also rejects NaN, +-inf
        big = np.finfo(float).max
        self._lower_finite = np.maximum(self._lower, -big)
        self._upper_finite = np.minimum(self._upper, big)
        # what a step writes (inputs and parameters change only through set_*)
        self._output_key = _index_key(np.flatnonzero([v.causality == "output" for v in table]))
        # per type the last validated value-reference list: get -> (vrs, key),
        # set -> (vrs, key, lower, upper); the host asks with the same lists every step
        no_vrs = ([], slice(0, 0))
        self._get_cache = {t: no_vrs for t in _TYPE_CODES}
        self._set_cache = {t: no_vrs + ([], [], False) for t in _TYPE_CODES}
        self._initialized = False
        self._terminated = False
        self._warned_saturation = set()
        self.failed = False
        self.first_error = ""
        self.time = 0.0
        self._model_parameters = None     # parameter values the model was built from
        for v in table:
            cls = _TYPE_CLASSES[v.type]
            start_value = None if v.causality == "output" else v.start
            self.register_variable(cls(
                v.name, start=start_value, causality=Fmi2Causality[v.causality],
                variability=Fmi2Variability[v.variability], description=v.description,
                getter=_unused_getter, setter=_unused_setter), nested=False)

    @property
    def time(self) -> float:
        """Where the last completed step ended (the start time before the first)."""
        return self._time

    @time.setter
    def time(self, value: float) -> None:
        self._time = value
        if self._status is not None:
            self._status.time = value

    @property
    def failed(self) -> bool:
        return self._failed

    @failed.setter
    def failed(self, value: bool) -> None:
        self._failed = value
        if self._status is not None:
            self._status.failed = bool(value)

    def log(self, msg, status=Fmi2Status.ok, category=None, debug=None):
        # pythonfmu 0.7.0 drops every message while the host's logging is off, and keeps
        # the text of every message it took from the queue (clearLogBuffer: a reference
        # never released): not queued then, but for errors, which an in-process host
        # reads from Fmi2Slave.log (crane_cosim.ssp.ecos_engine) and which come once per
        # refusal, not per step
        if self._status is None or self._status.logging or int(status) >= int(Fmi2Status.error):
            super().log(msg, status, category, debug)

    # ----------------------------------------------------------- hooks for models
    def initialize_model(self, parameters: Dict[str, float]) -> None:
        """Build the model from final parameter values and set initial outputs.

        Called once in ``exit_initialization_mode``.  Raise ``ValueError`` for
        inconsistent parameters; the message goes to the host log.
        """

    def advance(self, time: float, step_size: float) -> None:
        """Integrate from ``time`` to ``time + step_size``, reading inputs from
        and writing outputs to ``self.values``."""
        raise NotImplementedError

    def get_model_state(self) -> np.ndarray:
        """State kept outside ``self.values``, as float64 numbers (the mixin serializes it)."""
        return np.empty(0)

    def set_model_state(self, state: np.ndarray) -> None:
        """Restore what :meth:`get_model_state` returned (a float64 array, length not yet
        checked: raise ``ValueError`` naming what is wrong).  The model was built from
        the restored parameters before this is called."""

    # ------------------------------------------------------------- name helpers
    def index(self, name: str) -> int:
        """Value reference (index into ``self.values``) of variable ``name``."""
        return self.variable_table.value_reference(name)

    def indices(self, names) -> np.ndarray:
        """Value references of several variables, as an integer array."""
        return np.array([self.variable_table.value_reference(n) for n in names], dtype=int)

    def parameter_values(self) -> Dict[str, Any]:
        """Current parameter values by name (Booleans as bool, Integers as int)."""
        out = {}
        for i, v in enumerate(self.variable_table):
            if v.causality == "parameter":
                x = self.values[i]
                out[v.name] = bool(x) if v.type == "Boolean" else int(x) if v.type == "Integer" else float(x)
        return out

    # ------------------------------------------------------------ error report
    def report_error(self, message: str) -> None:
        """Log ``message`` with status error and put the slave in the failed state."""
        if not self.failed:
            self.first_error = message
        self.failed = True
        self._log_safely(message, Fmi2Status.error)

    def _log_safely(self, message: str, status) -> None:
        try:
            self.log(f"{self.instance_name}: {message}", status)
        except Exception:   # logging must not be the exception that reaches the wrapper
            pass

    def _refuse(self, what: str) -> bool:
        """Report and return True if ``what`` is not allowed in the current phase."""
        if self._terminated:
            self.report_error(f"{what} after fmi2Terminate refused")
            return True
        return False

    @staticmethod
    def _why(exc: BaseException) -> str:
        return f"{type(exc).__name__}: {exc}"

    # ------------------------------------------------------------ FMI lifecycle
    def setup_experiment(self, start_time: float, stop_time: Optional[float] = None,
                         tolerance: Optional[float] = None):
        try:
            if self._refuse("fmi2SetupExperiment"):
                return
            if self._initialized:
                self.report_error("fmi2SetupExperiment after initialization refused")
            elif not math.isfinite(start_time):
                self.report_error(f"start time {start_time!r} is not finite")
            else:
                self.time = float(start_time)
        except BaseException as exc:   # never let anything reach the C wrapper
            self.report_error(f"setup experiment failed: {self._why(exc)}")

    def enter_initialization_mode(self):
        try:
            if not self._refuse("fmi2EnterInitializationMode") and self._initialized:
                self.report_error("fmi2EnterInitializationMode after initialization refused")
        except BaseException as exc:
            self.report_error(f"enter initialization failed: {self._why(exc)}")

    def exit_initialization_mode(self):
        try:
            if self._refuse("fmi2ExitInitializationMode"):
                return
            if self._initialized:
                self.report_error("fmi2ExitInitializationMode called twice")
                return
            problem = self.bundle_problem or (self.bundle_guard.missing_in(self.resources)
                                              if self.bundle_guard is not None else "")
            if problem:
                self.report_error(problem)
                return
            problems = self._parameter_problems()
            if problems:
                self.report_error("invalid parameters: " + "; ".join(problems))
                return
            self._build_model()
            self._initialized = True
        except BaseException as exc:
            self.report_error(f"initialization failed: {self._why(exc)}")

    def _build_model(self) -> None:
        self.initialize_model(self.parameter_values())
        self._model_parameters = self.values[self._parameter_idx].copy()

    def terminate(self):
        try:
            self._terminated = True
        except BaseException:
            pass

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            return self._do_step(current_time, step_size)
        except BaseException as exc:
            self.report_error(f"step at t={current_time} (h={step_size}) failed: {self._why(exc)}")
            return False

    def _do_step(self, current_time: float, step_size: float) -> bool:
        if self.failed:
            self._log_safely(f"do_step at t={current_time} refused: the instance is in the error "
                             f"state since: {self.first_error}", Fmi2Status.error)
            return False
        if self._terminated:
            self.report_error("fmi2DoStep after fmi2Terminate refused")
            return False
        if not self._initialized:
            self.report_error("do_step called before exit_initialization_mode")
            return False
        if not (step_size > 0.0 and math.isfinite(step_size)):
            self.report_error(f"communication step size {step_size!r} is not a positive finite number")
            return False
        if not abs(current_time - self.time) <= STEP_TIME_TOLERANCE * max(1.0, abs(self.time)):
            self.report_error(f"do_step at t={current_time!r} refused: the last step ended at "
                              f"t={self.time!r} (steps must follow each other; restore a state to go back)")
            return False
        try:
            self.advance(current_time, step_size)
        except Exception as exc:
            self.report_error(f"step at t={current_time} (h={step_size}) failed: {self._why(exc)}")
            return False
        if not self.step_results_finite():
            bad = [self.variable_table[i].name for i in np.flatnonzero(~np.isfinite(self.values))]
            self.report_error(f"step at t={current_time} produced non-finite values: {bad}")
            return False
        self.time = current_time + step_size
        return True

    # ------------------------------------------------------------- get / set
    def _check(self, mask: np.ndarray, vrs: np.ndarray, what: str) -> bool:
        if vrs.size and (vrs.min() < 0 or vrs.max() >= mask.size or not mask[vrs].all()):
            bad = [int(r) for r in vrs if not (0 <= r < mask.size and mask[r])]
            verb, kind = what.split("_")
            self.report_error(f"{what} with invalid value references {bad[:10]}: not {kind.capitalize()} "
                              f"variables of this FMU that one can {verb} (0 .. {mask.size - 1})")
            return False
        return True

    def step_results_finite(self) -> bool:
        """True if what ``advance`` wrote is finite (default: every output value).
        Models that know it already (a flag of their step) override this."""
        return bool(np.isfinite(self.values[self._output_key]).all())

    def _get_key(self, type_name: str, vrs):
        """Index (slice or array) of a validated ``vrs`` list, None if invalid (reported)."""
        idx = np.asarray(vrs, dtype=int)
        if not self._check(self._gettable[type_name], idx, f"get_{type_name.lower()}"):
            return None
        key = _index_key(idx)
        if type(vrs) is list:
            self._get_cache[type_name] = (list(vrs), key)
        return key

    def get_real(self, vrs):
        try:
            cached, key = self._get_cache["Real"]
            if type(vrs) is not list or vrs != cached:
                key = self._get_key("Real", vrs)
                if key is None:
                    return [math.nan] * len(vrs)
            return self.values[key].tolist()
        except BaseException as exc:
            self.report_error(f"get_real failed: {self._why(exc)}")
            return [math.nan] * len(vrs)

    def get_integer(self, vrs):
        try:
            cached, key = self._get_cache["Integer"]
            if type(vrs) is not list or vrs != cached:
                key = self._get_key("Integer", vrs)
                if key is None:
                    return [0] * len(vrs)
            return [int(x) if math.isfinite(x) else 0 for x in self.values[key].tolist()]
        except BaseException as exc:
            self.report_error(f"get_integer failed: {self._why(exc)}")
            return [0] * len(vrs)

    def get_boolean(self, vrs):
        try:
            cached, key = self._get_cache["Boolean"]
            if type(vrs) is not list or vrs != cached:
                key = self._get_key("Boolean", vrs)
                if key is None:
                    return [False] * len(vrs)
            return self.values[key].astype(bool).tolist()      # nonzero -> True, as != 0.0
        except BaseException as exc:
            self.report_error(f"get_boolean failed: {self._why(exc)}")
            return [False] * len(vrs)

    def get_string(self, vrs):
        try:
            self.report_error(f"get_string with value references {list(vrs)[:10]}: this FMU has "
                              "no String variables")
            return [""] * len(vrs)
        except BaseException:
            return [""] * len(vrs)

    def set_string(self, vrs, values):
        try:
            self.report_error(f"set_string with value references {list(vrs)[:10]}: this FMU has "
                              "no String variables")
        except BaseException:
            pass

    def _store(self, type_name: str, vrs, values) -> None:
        if self._terminated:
            self.report_error(f"set_{type_name.lower()} after fmi2Terminate refused")
            return
        cached, key, lower, upper, fixed = self._set_cache[type_name]
        if type(vrs) is not list or vrs != cached:
            idx = np.asarray(vrs, dtype=int)
            if not self._check(self._settable[type_name], idx, f"set_{type_name.lower()}"):
                return
            # the finite bounds as lists: the fast path compares in Python
            key, lower, upper = _index_key(idx), self._lower_finite[idx].tolist(), self._upper_finite[idx].tolist()
            fixed = bool(self._fixed[idx].any())
            if type(vrs) is list:
                self._set_cache[type_name] = (list(vrs), key, lower, upper, fixed)
        if fixed and self._initialized:
            idx = np.asarray(vrs, dtype=int)
            names = [self.variable_table[i].name for i in idx[self._fixed[idx]]]
            self.report_error(f"fixed parameters {names} cannot change after initialization; "
                              "kept their values")
            return
        # fast path: as many values as references, all finite and within range (NaN
        # fails the comparisons), so no message and no saturation; for the 14 inputs
        # Python's comparisons are quicker than numpy's on a converted array
        if len(values) == len(lower) and all(map(_le, lower, values)) and all(map(_le, values, upper)):
            self.values[key] = values
            return
        self._store_checked(np.asarray(vrs, dtype=int), np.asarray(values, dtype=float))

    def _store_checked(self, idx: np.ndarray, x: np.ndarray) -> None:
        """Store with the messages: non-finite values refused, parameters out of range
        reported, inputs saturated to their range (warned once per input)."""
        if x.shape != idx.shape:
            self.report_error(f"{x.size} values for {idx.size} value references")
            return
        finite = np.isfinite(x)
        if not finite.all():
            names = [self.variable_table[i].name for i in idx[~finite]]
            self.report_error(f"non-finite value for {names}; kept previous values")
            idx, x = idx[finite], x[finite]
        for i, value in zip(idx.tolist(), x.tolist()):
            var = self.variable_table[i]
            if var.in_range(value):
                continue
            if var.causality == "parameter":
                if self._initialized:
                    self.report_error(f"parameter {var.name}={value} outside [{var.min}, {var.max}]")
            else:  # inputs saturate to their declared range
                if var.name not in self._warned_saturation:
                    self._warned_saturation.add(var.name)
                    self._log_safely(f"input {var.name}={value} outside [{var.min}, {var.max}], "
                                     "saturated", Fmi2Status.warning)
        self.values[idx] = x
        inputs = idx[self._is_input[idx]]
        if inputs.size:
            self.values[inputs] = np.clip(self.values[inputs], self._lower[inputs], self._upper[inputs])

    def _guarded_store(self, type_name, vrs, values):
        try:
            self._store(type_name, vrs, values)
        except BaseException as exc:
            self.report_error(f"set_{type_name.lower()} failed: {self._why(exc)}")

    def set_real(self, vrs, values):
        self._guarded_store("Real", vrs, values)

    def set_integer(self, vrs, values):
        self._guarded_store("Integer", vrs, values)

    def set_boolean(self, vrs, values):
        try:
            values = np.array(values, dtype=bool).astype(float)
        except BaseException as exc:
            self.report_error(f"set_boolean failed: {self._why(exc)}")
            return
        self._guarded_store("Boolean", vrs, values)

    def _parameter_problems(self, values: Optional[np.ndarray] = None) -> list:
        values = self.values if values is None else values
        problems = []
        for i in self._parameter_idx.tolist():
            v = self.variable_table[i]
            if not math.isfinite(values[i]):
                problems.append(f"{v.name} is not finite")
            elif not v.in_range(values[i]):
                problems.append(f"{v.name}={float(values[i])!r} outside [{v.min}, {v.max}]")
        return problems

    # ------------------------------------------------------------- FMU state
    # The state object pythonfmu keeps between fmi2GetFMUstate and fmi2SetFMUstate is
    # the serialized record itself (bytes): serializing it is the identity, and every
    # restore, from memory or from a host's bytes, goes through the same parser.
    @classmethod
    def _identity(cls) -> bytes:
        if "_state_identity" not in cls.__dict__:
            cls._state_identity = fmu_state.fingerprint(cls.__name__, cls.variable_table)
        return cls._state_identity

    def _get_fmu_state(self):
        try:
            flags = ((fmu_state.INITIALIZED if self._initialized else 0)
                     | (fmu_state.FAILED if self.failed else 0)
                     | (fmu_state.TERMINATED if self._terminated else 0))
            model = self.get_model_state() if self._initialized else np.empty(0)
            return fmu_state.encode(self._identity(), fmu_state.FmuState(
                self.time, flags, self.values, np.asarray(model, dtype=float)))
        except BaseException as exc:
            self.report_error(f"get FMU state failed: {self._why(exc)}")
            return b""

    def _set_fmu_state(self, state):
        try:
            self._restore(fmu_state.decode(state, self._identity(), len(self.values)))
        except fmu_state.StateError as exc:
            self.report_error(f"FMU state refused: {exc}")
        except BaseException as exc:
            self.report_error(f"FMU state refused: {self._why(exc)}")

    def _restore(self, s: fmu_state.FmuState) -> None:
        if s.flags & fmu_state.FAILED:
            raise fmu_state.StateError("the state was taken after an error")
        if not np.isfinite(s.values).all():
            bad = [self.variable_table[i].name for i in np.flatnonzero(~np.isfinite(s.values))]
            raise fmu_state.StateError(f"non-finite values for {bad[:10]}")
        problems = self._parameter_problems(s.values)
        if problems:
            raise fmu_state.StateError("invalid parameters: " + "; ".join(problems))
        keep = self.values.copy(), self.time, self._initialized, self._model_parameters
        try:
            self.values[:] = s.values
            self.time = s.time
            initialized = bool(s.flags & fmu_state.INITIALIZED)
            if initialized:
                # the model simulates with the state's parameters, not the ones it was built with
                params = s.values[self._parameter_idx]
                if self._model_parameters is None or not np.array_equal(params, self._model_parameters):
                    self._build_model()
                    self.values[:] = s.values
                self.set_model_state(s.model)
            self._initialized = initialized
            self._terminated = bool(s.flags & fmu_state.TERMINATED)
            self.failed, self.first_error = False, ""   # FMI: restoring a state recovers from an error
        except BaseException:
            self.values[:], self.time, self._initialized, self._model_parameters = keep
            raise

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return state if isinstance(state, bytes) else b""

    @staticmethod
    def _fmu_state_from_bytes(state) -> bytes:
        try:
            return bytes(state)
        except BaseException:
            return b""
