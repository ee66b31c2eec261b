"""Running a package in libcosim (PyPI ``libcosimpy``), as written.

Unlike the Ecos engine, nothing is rewritten: the archive (or, for a variant,
its ``NAME.ssd``) goes to ``CosimExecution.from_ssp_file``.  libcosim reads
SSP 1.0 with these limits, which this engine checks first so that it never
runs on values other than those the package states:

* it applies the *first* ``ParameterBinding`` of each component, with names
  taken as they are: no ``prefix``, no ``ParameterMapping``, no system-level
  bindings, no parameter units; a name it cannot resolve is only a warning
  ("SSP parameter set ...: No such variable"), which this engine turns into an
  error;
* connections carry only ``ssc:LinearTransformation``;
* without the ``com.opensimulationplatform`` step-size annotation it needs the
  step explicitly (``from_ssp_file(path, step)``);
* its time-series observer has Real and Integer samples only, so Boolean and
  String variables cannot be recorded.

Rows: libcosim's clock is integer nanoseconds; every FMU gets the same
communication points as in the runner.  Outputs are libcosim's observed
values (time series for the start row, last values after each step); a
connection's end column holds the value handed to the input for the next
step, computed from its start sample and transformation exactly as the
runner's masters record it (libcosim's own input sample lags one step).
libcosim initializes inside its first step, so :meth:`LibcosimEngine.initialize`
takes that step and returns the step-0 sample.

libcosim logs to the process's standard output (file descriptor 1); the
engine diverts it into a temporary file for the run, to count unresolved
bindings and to quote an FMU's first error message when a step fails.
"""

import ctypes
import os
import re
import tempfile

from .errors import SSPError
from .units import UnitConversion

NANOSECONDS = 1_000_000_000
UNRESOLVED = re.compile(r"\[warning\]\s+SSP parameter set (.*)")
FMU_MESSAGE = re.compile(r"\[FMI status=(?:error|fatal|discard)[^\]]*\]\s*(.*)")


def libcosim_readable(structure, parameter_set=None):
    """Why libcosim would not read this package as the runner does, or None.

    Parameters
    ----------
    structure : SystemStructure
    parameter_set : str, optional
        The runner's parameter-set filter (libcosim has none).
    """
    if parameter_set is not None:
        return "libcosim applies the first binding of every component; it has no parameter-set choice"
    if structure.system_bindings:
        return "libcosim does not read system-level ParameterBindings"
    for name, component in structure.components.items():
        bindings = component.parameter_bindings
        if len(bindings) > 1:
            return (f"component {name!r} has {len(bindings)} ParameterBindings; libcosim applies only the "
                    "first (SSP 1.0 applies all, later ones overriding)")
        for binding in bindings:
            if binding.prefix:
                return f"component {name!r}: libcosim ignores the binding prefix {binding.prefix!r}"
            if binding.mapping:
                return f"component {name!r}: libcosim ignores the ParameterMapping {binding.mapping_origin!r}"
    for connection in structure.connections:
        if isinstance(connection.transformation, UnitConversion):
            return f"{connection.label}: libcosim reads no ssc:UnitConversion"
    return None


class _StdoutCapture:
    """File descriptor 1 diverted into a temporary file (libcosim's log)."""

    def __init__(self):
        self.file = tempfile.TemporaryFile(mode="w+b")
        self._saved = os.dup(1)
        os.dup2(self.file.fileno(), 1)

    def text(self):
        """Everything logged so far."""
        self.file.seek(0)
        return self.file.read().decode(errors="replace")

    def close(self):
        """Give file descriptor 1 back."""
        if self._saved is not None:
            os.dup2(self._saved, 1)
            os.close(self._saved)
            self._saved = None
            self.file.close()


class LibcosimEngine:
    """Runs a package in libcosim, as written.

    Parameters
    ----------
    plan : SystemPlan
    recorded : sequence of str
        ``'Component.variable'`` columns.
    step_size : float
        Macro step [s]; passed to libcosim only if it differs from the package's.
    package : path-like
        The ``.ssp`` archive or directory the plan was read from.
    """

    def __init__(self, plan, recorded, step_size, package):
        try:
            from libcosimpy.CosimEnums import CosimVariableType
            from libcosimpy.CosimExecution import CosimExecution
            from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
            from libcosimpy.CosimObserver import CosimObserver
            from libcosimpy._internal import libcosimc
        except ImportError as error:
            raise SSPError(f"the libcosim engine needs libcosimpy ({error})") from None
        structure = plan.structure
        reason = libcosim_readable(structure, plan.parameter_set)
        if reason:
            raise SSPError(f"libcosim would not read this package as written: {reason}")
        self.recorded = list(recorded)
        self._library = libcosimc()
        self._sources = {c.end_name: c for c in plan.connections}
        self._sampled = self._sampled_variables(plan)
        self._step_number = 0
        self._first_returned = False
        self._pending = None
        source = str(package) if structure.ssd_name == "SystemStructure.ssd" else \
            str(structure.directory / structure.ssd_name)
        log_output_level(CosimLogLevel.WARNING)
        self._log = _StdoutCapture()
        self.execution = self.observer = self.last_values = None
        try:
            if structure.default_experiment.step_size == step_size:
                self.execution = CosimExecution.from_ssp_file(source)
            else:
                self.execution = CosimExecution.from_ssp_file(source, round(step_size * NANOSECONDS))
        except AssertionError:
            self._log.close()
            raise SSPError(f"libcosim could not load the package: {self._last_error()}") from None
        # libcosim applies each set twice (as a named set and as the default), so it warns twice
        unresolved = list(dict.fromkeys(UNRESOLVED.findall(self._log.text())))
        if unresolved:
            self.close()
            raise SSPError(f"libcosim left {len(unresolved)} parameter(s) unresolved, first: {unresolved[0]}")
        self._index = {info.name.decode(): info.index for info in self.execution.slave_infos()}
        # the time series give the step-0 sample (taken inside the first step); the
        # last-value observer every later one (the time series' look-up by step number
        # walks the series: quadratic over a run)
        self.observer = CosimObserver.create_time_series()
        self.last_values = CosimObserver.create_last_value()
        self.execution.add_observer(self.observer)
        self.execution.add_observer(self.last_values)
        self._kinds = {"Real": CosimVariableType.REAL, "Integer": CosimVariableType.INTEGER}
        for _, component, reference, type_name in self._sampled:
            self.observer.start_time_series(self._index[component], reference, self._kinds[type_name])
        self._get_samples = {"Real": self._library.cosim_observer_slave_get_real_samples,
                             "Integer": self._library.cosim_observer_slave_get_integer_samples}
        for function in self._get_samples.values():
            function.restype = ctypes.c_int64
        self._groups = {}
        for name, component, reference, type_name in self._sampled:
            self._groups.setdefault((component, type_name), []).append((name, reference))

    def _sampled_variables(self, plan):
        """``[(column, component, value reference, type)]`` read from libcosim's time series."""
        sampled = []
        wanted = [(c.start_name, c.type_name) for c in plan.connections]
        wanted += [(name, None) for name in self.recorded if name not in self._sources]
        for name, _ in wanted:
            component, variable = name.split(".", 1)
            description = plan.components[component].variables[variable]
            if description.type not in ("Real", "Integer"):
                raise SSPError(f"{name!r} is {description.type}: libcosim's time series record only Real and "
                               "Integer variables")
            entry = (name, component, description.valueReference, description.type)
            if entry not in sampled:
                sampled.append(entry)
        return sampled

    def _last_error(self):
        function = self._library.cosim_last_error_message
        function.restype = ctypes.c_char_p
        message = function()
        return message.decode(errors="replace") if message else "no message"

    def _sample(self, component, reference, type_name, step_number):
        c_type = ctypes.c_double if type_name == "Real" else ctypes.c_int
        values, steps, times = (c_type * 1)(), (ctypes.c_int64 * 1)(), (ctypes.c_int64 * 1)()
        got = self._get_samples[type_name](self.observer.ptr(), ctypes.c_int(self._index[component]),
                                           ctypes.c_uint32(reference), ctypes.c_int64(step_number),
                                           ctypes.c_size_t(1), values, steps, times)
        if got != 1 or steps[0] != step_number:
            raise RuntimeError(f"libcosim has no sample of {component} reference {reference} at step {step_number}")
        return values[0]

    def _latest(self):
        sampled = {}
        for (component, type_name), entries in self._groups.items():
            read = self.last_values.last_real_values if type_name == "Real" else \
                self.last_values.last_integer_values
            values = read(self._index[component], [reference for _, reference in entries])
            sampled.update({name: value for (name, _), value in zip(entries, values)})
        return sampled

    def _row(self, step_number):
        if step_number == 0:
            sampled = {name: self._sample(component, reference, type_name, 0)
                       for name, component, reference, type_name in self._sampled}
            for _, component, reference, type_name in self._sampled:
                self.observer.stop_time_series(self._index[component], reference, self._kinds[type_name])
        else:
            sampled = self._latest()
        row = {}
        for name in self.recorded:
            connection = self._sources.get(name)
            if connection is None:
                row[name] = sampled[name]
                continue
            value = sampled[connection.start_name]
            if connection.transformation is not None:
                value = connection.transformation.apply(value)
            row[name] = value
        return row

    def _fmu_message(self):
        messages = FMU_MESSAGE.findall(self._log.text())
        return " ".join(messages[0].split()) if messages else None

    def _step(self, time):
        if not self.execution.step(1):
            message = self._fmu_message() or self._last_error()
            raise RuntimeError(f"libcosim step from t={time:g} s failed: {message}")
        self._step_number += 1

    def initialize(self, start_time, stop_time):
        """Take libcosim's first step (which initializes; its sample is the step-0 row).

        A failure of that first step is raised by the next :meth:`step`, after
        the start row has been written.
        """
        try:
            self._step(start_time)
        except RuntimeError as error:
            self._pending = error

    def step(self, time, step_size):
        """One macro step from ``time`` (the first was taken by :meth:`initialize`)."""
        if self._pending is not None:
            raise self._pending
        if self._first_returned:
            self._step(time)
        self._first_returned = True

    def read_recorded(self):
        """Values of the recorded variables: the step-0 sample until :meth:`step` was called."""
        return self._row(self._step_number if self._first_returned else 0)

    def close(self):
        """Release the execution and give the standard output back."""
        self.observer = self.last_values = None
        self.execution = None
        self._log.close()
