"""One FMU of a system, driven through fmpy's :class:`~fmpy.fmi2.FMU2Slave`.

The FMU is instantiated with logging on and a logger that keeps its warning
and error messages, so that a failing call is reported with the FMU's own
words (:meth:`FmuInstance.failure`), not only fmpy's status code.
"""

import shutil
from ctypes import byref

from fmpy import calloc, extract, free
from fmpy.fmi1 import FMICallException, printLogMessage
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

from .errors import SSPError

STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")
_SINKS = {}
"""Instance name -> message lists of the open instances of that name."""
_CALLBACKS = []


def _log(component, instance_name, status, category, message):
    sinks = _SINKS.get(instance_name.decode(errors="replace"))
    if not sinks:  # an instance opened elsewhere in this process: fmpy's default behaviour
        printLogMessage(component, instance_name, status, category, message)
    elif 0 < status < len(STATUS_NAMES):
        text = " ".join(message.decode(errors="replace").split())
        for sink in sinks:
            sink.append((STATUS_NAMES[status], text))


def _callbacks():
    """The one callback structure of all instances: fmpy's variadic-logger proxy is process-wide,
    so messages are told apart by the instance name they carry."""
    if not _CALLBACKS:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        _CALLBACKS.append(callbacks)
    return _CALLBACKS[0]


def _coerce(type_name, value):
    if type_name == "Real":
        return float(value)
    if type_name in ("Integer", "Enumeration"):
        return int(value)
    if type_name == "Boolean":
        return bool(value)
    return str(value)


class FmuInstance:
    """An instantiated co-simulation FMU with typed get/set by variable name.

    Parameters
    ----------
    plan : ComponentPlan
        The validated component (model description and parameters).
    """

    def __init__(self, plan):
        self.name = plan.name
        self.plan = plan
        description = plan.model_description
        self._directory = extract(str(plan.fmu_path))
        self.slave = FMU2Slave(guid=description.guid, unzipDirectory=self._directory,
                               modelIdentifier=description.coSimulation.modelIdentifier,
                               instanceName=plan.name)
        self._instantiated = False
        self.messages = []
        """``(status name, message)`` of every warning or error the FMU logged."""
        _SINKS.setdefault(plan.name, []).append(self.messages)

    def failure(self, call, error):
        """One-line description of a failed FMI call, quoting the FMU's first error message."""
        quoted = [text for status, text in self.messages if status in ("error", "fatal")] or \
            [text for _, text in self.messages]
        said = f": {quoted[0]}" if quoted else " (the FMU logged no message)"
        return f"component {self.name!r}: {call} returned {error}{said}"

    def _grouped(self, names):
        groups = {}
        for name in names:
            variable = self.plan.variables[name]
            groups.setdefault(variable.type, []).append((name, variable.valueReference))
        return groups

    def get(self, names):
        """Values of the named variables.

        Parameters
        ----------
        names : sequence of str
            Variable names of this FMU.

        Returns
        -------
        dict of str to value
        """
        values = {}
        for type_name, entries in self._grouped(names).items():
            references = [reference for _, reference in entries]
            if type_name == "Real":
                read = self.slave.getReal(references)
            elif type_name in ("Integer", "Enumeration"):
                read = self.slave.getInteger(references)
            elif type_name == "Boolean":
                read = self.slave.getBoolean(references)
            else:
                read = [text.decode() for text in self.slave.getString(references)]
            values.update({name: value for (name, _), value in zip(entries, read)})
        return values

    def set(self, values):
        """Set variables from a ``{name: value}`` dict."""
        for type_name, entries in self._grouped(values).items():
            references = [reference for _, reference in entries]
            typed = [_coerce(type_name, values[name]) for name, _ in entries]
            if type_name == "Real":
                self.slave.setReal(references, typed)
            elif type_name in ("Integer", "Enumeration"):
                self.slave.setInteger(references, typed)
            elif type_name == "Boolean":
                self.slave.setBoolean(references, typed)
            else:
                self.slave.setString(references, [text.encode() for text in typed])

    def instantiate(self, start_time, stop_time):
        """Instantiate, set up the experiment and apply the bound parameters."""
        self.slave.instantiate(callbacks=_callbacks(), loggingOn=True)
        self._instantiated = True
        categories = [c for c in self.plan.model_description.logCategories
                      if c.name in ("logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal")]
        if categories:  # pythonfmu forwards only the messages of categories switched on
            self.slave.setDebugLogging(True, [c.name for c in categories])
        self.slave.setupExperiment(startTime=start_time, stopTime=stop_time)
        try:
            self.set({parameter.variable: parameter.value for parameter in self.plan.parameters})
        except Exception as error:
            raise SSPError(f"component {self.name!r}: setting parameters failed ({error})") from None

    def do_step(self, time, step_size):
        """Advance from ``time`` by ``step_size``.

        Raises
        ------
        RuntimeError
            If the FMU does not return fmi2OK (or fmi2Warning), with its own message.
        """
        try:
            self.slave.doStep(currentCommunicationPoint=time, communicationStepSize=step_size)
        except FMICallException as error:
            raise RuntimeError(self.failure(f"fmi2DoStep at t={time:g} s", _status(error))) from None

    def call(self, name, *arguments):
        """Call an fmpy method of the slave; a non-OK status raises RuntimeError with the FMU's message."""
        try:
            return getattr(self.slave, name)(*arguments)
        except FMICallException as error:
            raise RuntimeError(self.failure(name, _status(error))) from None

    def close(self):
        """Terminate, free the instance and delete the extracted FMU."""
        try:
            if self._instantiated:
                self.slave.terminate()
                # fmi2FreeInstance without fmpy's dlclose: unloading a pythonfmu
                # binary while the interpreter still holds objects it created
                # corrupts the heap at interpreter exit (seen as SIGABRT,
                # "corrupted double-linked list", in about 1 run in 4).
                self.slave.fmi2FreeInstance(self.slave.component)
        finally:
            self._instantiated = False
            sinks = _SINKS.get(self.name, [])
            if any(sink is self.messages for sink in sinks):
                sinks[:] = [sink for sink in sinks if sink is not self.messages]
            shutil.rmtree(self._directory, ignore_errors=True)


def _status(error):
    status = getattr(error, "status", None)
    return STATUS_NAMES[status] if isinstance(status, int) and 0 <= status < len(STATUS_NAMES) else str(error)
