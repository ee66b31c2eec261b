"""One co-simulation FMU instance, driven through fmpy's :class:`~fmpy.fmi2.FMU2Slave`.

Every run in this package (``run --engine fmu``, ``demo``, ``sweep``, the SSP
runner's fmpy masters) goes through :class:`FmuSession`:

- variables are got and set by name, typed from the model description;
- the FMU logs into the session (:attr:`FmuSession.messages`): one callback
  structure for the whole process, because fmpy's variadic-logger proxy is
  process-wide, so messages are told apart by the instance name they carry;
- every FMI call's status is checked: a call that does not return fmi2OK or
  fmi2Warning raises :class:`FmuRefused`, quoting the FMU's own first error.

pythonfmu binaries must not be unloaded while the interpreter lives (fmpy's
``freeInstance`` does ``dlclose``; that corrupts the heap at exit), so
:meth:`FmuSession.close` calls ``fmi2FreeInstance`` only.
"""
from __future__ import annotations

import contextlib
import shutil
from ctypes import byref

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException, printLogMessage
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

__all__ = ["FmuSession", "FmuRefused", "STATUS_NAMES"]

STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")
ERROR = 3
_SINKS: dict = {}
"""Instance name -> message lists of the open sessions of that name."""
_CALLBACKS: list = []
# categories pythonfmu forwards only when switched on
_STATUS_CATEGORIES = ("logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal")


def _log(component, instance_name, status, category, message):
    sinks = _SINKS.get(instance_name.decode(errors="replace"))
    if not sinks:  # an instance opened elsewhere in this process: fmpy's default behaviour
        printLogMessage(component, instance_name, status, category, message)
    elif 0 < status < len(STATUS_NAMES):
        text = " ".join(message.decode(errors="replace").split())
        for sink in sinks:
            sink.append((status, text))


def _callbacks():
    """The one callback structure of all sessions (fmpy's logger proxy formats the message)."""
    if not _CALLBACKS:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        _CALLBACKS.append(callbacks)
    return _CALLBACKS[0]


def _modules_kept():
    # loading a pythonfmu FMU swaps this process's project modules for the FMU's copies;
    # imported here, not at the top: fmu_run imports this module
    from .fmu_run import project_modules_kept
    return project_modules_kept()


class FmuRefused(RuntimeError):
    """An FMI call that returned discard, error or fatal (or an instance not created).

    Attributes: ``instance``, ``call`` (e.g. ``"fmi2DoStep"``), ``status`` (its name),
    ``time`` (of a step, else None), ``fmu_message`` (the FMU's first error message,
    else its first message, else None) and ``messages`` (every error message).
    """

    def __init__(self, instance, call, status, messages=(), time=None):
        self.instance, self.call, self.status, self.time = instance, call, status, time
        self.messages = [text for level, text in messages if level >= ERROR]
        quoted = self.messages or [text for _, text in messages]
        self.fmu_message = quoted[0] if quoted else None
        at = f" at t={time:g} s" if time is not None else ""
        said = f": {self.fmu_message}" if self.fmu_message else " (the FMU logged no message)"
        super().__init__(f"component {instance!r}: {call}{at} returned {status}{said}")

    def __reduce__(self):       # picklable (dask sends a worker's exception back)
        return (_refused, (self.instance, self.call, self.status, self.messages, self.time, self.fmu_message))


def _refused(instance, call, status, messages, time, fmu_message):
    error = FmuRefused(instance, call, status, [(ERROR, m) for m in messages], time)
    error.fmu_message = fmu_message
    return error


def _status(error) -> str:
    status = getattr(error, "status", None)
    return STATUS_NAMES[status] if isinstance(status, int) and 0 <= status < len(STATUS_NAMES) else str(error)


def _typed(type_name, value):
    if type_name == "Real":
        return float(value)
    if type_name in ("Integer", "Enumeration"):
        return int(value)
    if type_name == "Boolean":
        return bool(value)
    return str(value)


class FmuSession:
    """An extracted co-simulation FMU and its instance (created by :meth:`instantiate`).

    Parameters
    ----------
    fmu_path : path-like
    name : str
        Instance name (messages are routed by it).
    model_description : fmpy ModelDescription, optional
        Read from the FMU when not given.
    """

    def __init__(self, fmu_path, name, model_description=None):
        self.name = name
        self.fmu_path = str(fmu_path)
        self.model_description = model_description or read_model_description(self.fmu_path)
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self._directory = extract(self.fmu_path)
        self.slave = FMU2Slave(guid=self.model_description.guid, unzipDirectory=self._directory,
                               modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                               instanceName=name)
        self.messages = []
        """``(status, text)`` of every warning or error the FMU logged since (re)starting."""
        self._instantiated = False
        self._failed = False
        _SINKS.setdefault(name, []).append(self.messages)

    # ------------------------------------------------------------------ calls
    def errors(self) -> list:
        """The FMU's messages of status error or fatal since (re)starting."""
        return [text for status, text in self.messages if status >= ERROR]

    def _call(self, call, function, *arguments, time=None):
        try:
            return function(*arguments)
        except FMICallException as error:
            self._failed = _status(error) in ("error", "fatal")
            raise FmuRefused(self.name, call, _status(error), self.messages, time) from None

    def instantiate(self):
        """fmi2Instantiate with logging on; the FMU's status categories switched on."""
        with _modules_kept():
            try:
                self.slave.instantiate(callbacks=_callbacks(), loggingOn=True)
            except FMICallException as error:
                raise FmuRefused(self.name, "fmi2Instantiate", _status(error), self.messages) from None
            except Exception:          # fmpy: "Failed to instantiate model" (NULL instance)
                raise FmuRefused(self.name, "fmi2Instantiate", "no instance", self.messages) from None
        self._instantiated = True
        categories = [c.name for c in self.model_description.logCategories if c.name in _STATUS_CATEGORIES]
        if categories:
            self._call("fmi2SetDebugLogging", self.slave.setDebugLogging, True, categories)

    def setup_experiment(self, start_time=0.0, stop_time=None):
        self._call("fmi2SetupExperiment", self.slave.setupExperiment, None, start_time, stop_time)

    def enter_initialization_mode(self):
        self._call("fmi2EnterInitializationMode", self.slave.enterInitializationMode)

    def exit_initialization_mode(self):
        self._call("fmi2ExitInitializationMode", self.slave.exitInitializationMode)

    def reset(self):
        """fmi2Reset: the instance as instantiated, its messages cleared."""
        self.messages.clear()
        with _modules_kept():
            self._call("fmi2Reset", self.slave.reset)
        self._failed = False

    def step(self, time, step_size):
        """fmi2DoStep from ``time`` by ``step_size``."""
        self._call("fmi2DoStep", self.slave.doStep, time, step_size, time=time)

    # ------------------------------------------------------------------ values
    def _grouped(self, names):
        groups = {}
        for position, name in enumerate(names):
            variable = self.variables[name]
            groups.setdefault(variable.type, []).append((position, name, variable.valueReference))
        return groups

    def _access(self, type_name, direction):
        """(FMI function name, fmpy method) that gets or sets variables of ``type_name``."""
        kind = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}.get(
            type_name, "String")
        method = getattr(self.slave, f"{direction}{kind}")
        if kind == "String" and direction == "get":     # fmpy gets bytes (and encodes what it sets)
            return "fmi2GetString", lambda refs: [text.decode() for text in method(refs)]
        return f"fmi2{direction.capitalize()}{kind}", method

    def get(self, names) -> dict:
        """``{name: value}`` of the named variables (typed)."""
        values = {}
        for type_name, entries in self._grouped(names).items():
            call, get = self._access(type_name, "get")
            read = self._call(call, get, [reference for _, _, reference in entries])
            values.update({name: value for (_, name, _), value in zip(entries, read)})
        return values

    def set(self, values: dict):
        """Set variables from a ``{name: value}`` dict (values converted to their type)."""
        for type_name, entries in self._grouped(list(values)).items():
            call, put = self._access(type_name, "set")
            self._call(call, put, [reference for _, _, reference in entries],
                       [_typed(type_name, values[name]) for _, name, _ in entries])

    def reader(self, names):
        """A function returning the values of ``names`` as floats, in that order (one
        FMI call per type; for the outputs read after every step)."""
        groups = [(self._access(t, "get"), [r for _, _, r in e], [p for p, _, _ in e])
                  for t, e in self._grouped(names).items()]
        count = len(names)

        def read():
            row = [0.0] * count
            for (call, get), references, positions in groups:
                for position, value in zip(positions, self._call(call, get, references)):
                    row[position] = float(value)
            return row
        return read

    def writer(self, names):
        """A function setting ``names`` from a sequence of values in that order."""
        groups = [(t, self._access(t, "set"), [r for _, _, r in e], [p for p, _, _ in e])
                  for t, e in self._grouped(names).items()]

        def write(values):
            for type_name, (call, put), references, positions in groups:
                self._call(call, put, references, [_typed(type_name, values[p]) for p in positions])
        return write

    # ------------------------------------------------------------------ end
    def close(self):
        """fmi2Terminate (unless the FMU failed), fmi2FreeInstance (no dlclose), extracted files removed."""
        try:
            if self._instantiated:
                if not self._failed:
                    with contextlib.suppress(FMICallException):
                        self.slave.terminate()
                self.slave.fmi2FreeInstance(self.slave.component)
        finally:
            self._instantiated = False
            sinks = _SINKS.get(self.name, [])
            sinks[:] = [sink for sink in sinks if sink is not self.messages]
            if not sinks:
                _SINKS.pop(self.name, None)
            shutil.rmtree(self._directory, ignore_errors=True)
