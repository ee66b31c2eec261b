"""One FMU of a system, driven through fmpy's :class:`~fmpy.fmi2.FMU2Slave`."""

import shutil

from fmpy import extract
from fmpy.fmi2 import FMU2Slave

from .errors import SSPError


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
        self.slave.instantiate()
        self._instantiated = True
        self.slave.setupExperiment(startTime=start_time, stopTime=stop_time)
        try:
            self.set({parameter.variable: parameter.value for parameter in self.plan.parameters})
        except Exception as error:
            raise SSPError(f"component {self.name!r}: setting parameters failed ({error})") from None

    def do_step(self, time, step_size):
        """Advance from ``time`` by ``step_size``."""
        self.slave.doStep(currentCommunicationPoint=time, communicationStepSize=step_size)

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
            shutil.rmtree(self._directory, ignore_errors=True)
