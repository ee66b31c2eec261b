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
(``handle_py_exception`` in ``PySlaveInstance.cpp``); the host may then crash in
``fmi2FreeInstance``.  No Python return value maps to ``fmi2Error``:
``do_step`` returning ``False`` gives ``fmi2Discard`` with
``fmi2GetBooleanStatus(fmi2Terminated) = true``; everything else gives
``fmi2OK``.  Therefore this mixin never lets an exception out: it logs the
problem with ``Fmi2Status.error`` (forwarded to the host's logger when the host
enabled logging), enters a *failed* state, and every later ``do_step`` returns
``False`` (``fmi2Discard``).
"""
from __future__ import annotations

import copy
import math
import pickle
from typing import Any, ClassVar, Dict, Optional

import numpy as np
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment

from .variables import VariableTable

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

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        table = self.variable_table
        start, stop, step = self.default_experiment_values
        self.default_experiment = DefaultExperiment(start_time=start, stop_time=stop, step_size=step)
        self.values = np.array([float(v.start) for v in table], dtype=float)
        codes = np.array([_TYPE_CODES[v.type] for v in table], dtype=int)
        settable = np.array([v.causality in ("input", "parameter") for v in table])
        self._gettable = {t: codes == c for t, c in _TYPE_CODES.items()}
        self._settable = {t: (codes == c) & settable for t, c in _TYPE_CODES.items()}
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
        self._set_cache = {t: no_vrs + (np.empty(0), np.empty(0)) for t in _TYPE_CODES}
        self._initialized = False
        self._warned_saturation = set()
        self.failed = False
        self.time = 0.0
        for v in table:
            cls = _TYPE_CLASSES[v.type]
            start_value = None if v.causality == "output" else v.start
            self.register_variable(cls(
                v.name, start=start_value, causality=Fmi2Causality[v.causality],
                variability=Fmi2Variability[v.variability], description=v.description,
                getter=_unused_getter, setter=_unused_setter), nested=False)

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

    def get_model_state(self) -> Any:
        """State kept outside ``self.values`` (deep-copied and pickled by the mixin)."""
        return None

    def set_model_state(self, state: Any) -> None:
        """Restore what :meth:`get_model_state` returned."""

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
        self.failed = True
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)

    # ------------------------------------------------------------ FMI lifecycle
    def setup_experiment(self, start_time: float, stop_time: Optional[float] = None,
                         tolerance: Optional[float] = None):
        self.time = float(start_time)

    def exit_initialization_mode(self):
        try:
            problems = self._parameter_problems()
            if problems:
                self.report_error("invalid parameters: " + "; ".join(problems))
                return
            self.initialize_model(self.parameter_values())
            self._initialized = True
        except Exception as exc:  # never let an exception reach the C wrapper
            self.report_error(f"initialization failed: {type(exc).__name__}: {exc}")

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.failed:
            self.report_error(f"do_step at t={current_time} refused: the slave is in the error state")
            return False
        if not self._initialized:
            self.report_error("do_step called before exit_initialization_mode")
            return False
        try:
            self.advance(current_time, step_size)
        except Exception as exc:
            self.report_error(f"step at t={current_time} (h={step_size}) failed: {type(exc).__name__}: {exc}")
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
            self.report_error(f"{what} with invalid value references {vrs.tolist()}")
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
        cached, key = self._get_cache["Real"]
        if type(vrs) is not list or vrs != cached:
            key = self._get_key("Real", vrs)
            if key is None:
                return [math.nan] * len(vrs)
        return self.values[key].tolist()

    def get_integer(self, vrs):
        cached, key = self._get_cache["Integer"]
        if type(vrs) is not list or vrs != cached:
            key = self._get_key("Integer", vrs)
            if key is None:
                return [0] * len(vrs)
        return self.values[key].astype(int).tolist()

    def get_boolean(self, vrs):
        cached, key = self._get_cache["Boolean"]
        if type(vrs) is not list or vrs != cached:
            key = self._get_key("Boolean", vrs)
            if key is None:
                return [False] * len(vrs)
        return self.values[key].astype(bool).tolist()      # nonzero -> True, as != 0.0

    def _store(self, type_name: str, vrs, values) -> None:
        cached, key, lower, upper = self._set_cache[type_name]
        if type(vrs) is not list or vrs != cached:
            idx = np.asarray(vrs, dtype=int)
            if not self._check(self._settable[type_name], idx, f"set_{type_name.lower()}"):
                return
            key, lower, upper = _index_key(idx), self._lower_finite[idx], self._upper_finite[idx]
            if type(vrs) is list:
                self._set_cache[type_name] = (list(vrs), key, lower, upper)
        x = np.asarray(values, dtype=float)
        # fast path: all finite and within range, so no message and no saturation
        if x.shape == lower.shape and np.count_nonzero((lower <= x) & (x <= upper)) == x.size:
            self.values[key] = x
            return
        self._store_checked(np.asarray(vrs, dtype=int), x)

    def _store_checked(self, idx: np.ndarray, x: np.ndarray) -> None:
        """Store with the messages: non-finite values refused, parameters out of range
        reported, inputs saturated to their range (warned once per input)."""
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
                    self.log(f"{self.instance_name}: input {var.name}={value} outside "
                             f"[{var.min}, {var.max}], saturated", Fmi2Status.warning)
        self.values[idx] = x
        inputs = idx[self._is_input[idx]]
        if inputs.size:
            self.values[inputs] = np.clip(self.values[inputs], self._lower[inputs], self._upper[inputs])

    def set_real(self, vrs, values):
        self._store("Real", vrs, values)

    def set_integer(self, vrs, values):
        self._store("Integer", vrs, values)

    def set_boolean(self, vrs, values):
        self._store("Boolean", vrs, np.array(values, dtype=bool).astype(float))

    def _parameter_problems(self) -> list:
        problems = []
        for i, v in enumerate(self.variable_table):
            if v.causality == "parameter":
                if not math.isfinite(self.values[i]):
                    problems.append(f"{v.name} is not finite")
                elif not v.in_range(self.values[i]):
                    problems.append(f"{v.name}={self.values[i]:g} outside [{v.min}, {v.max}]")
        return problems

    # ------------------------------------------------------------- FMU state
    def _get_fmu_state(self) -> Dict[str, Any]:
        try:
            return {"values": self.values.copy(), "time": self.time, "failed": self.failed,
                    "initialized": self._initialized,
                    "model": copy.deepcopy(self.get_model_state())}
        except Exception as exc:
            self.report_error(f"get FMU state failed: {type(exc).__name__}: {exc}")
            return {}

    def _set_fmu_state(self, state: Dict[str, Any]):
        try:
            self.values[:] = state["values"]
            self.time = state["time"]
            self.failed = state["failed"]
            self._initialized = state["initialized"]
            self.set_model_state(copy.deepcopy(state["model"]))
        except Exception as exc:
            self.report_error(f"set FMU state failed: {type(exc).__name__}: {exc}")

    @staticmethod
    def _fmu_state_to_bytes(state: Dict[str, Any]) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> Dict[str, Any]:
        return pickle.loads(state)
