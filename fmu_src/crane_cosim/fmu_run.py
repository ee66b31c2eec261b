"""Scenarios through the TruckCrane FMU: building it when stale, fmpy runs, reusable instances.

:func:`run_scenario_fmu` drives the FMU with :func:`fmpy.simulate_fmu` (an input
table sampled on the output grid, start values from the scenario's parameters); it
returns the same structured array as :func:`truck_crane.api.run_scenario`.
:class:`CraneFmu` keeps one instantiated FMU for many runs (``fmi2Reset`` between
them), as the sweep workers do.

pythonfmu binaries must not be unloaded while the interpreter lives (fmpy's
``freeInstance`` does ``dlclose``; that corrupts the heap at exit), so instances are
released with ``fmi2FreeInstance`` only.
"""
from __future__ import annotations

import atexit
import math
import shutil
from pathlib import Path

import numpy as np

from crane_fmi import pythonfmu_compat
from truck_crane.api import result_dtype
from truck_crane.parameters import PARAMETERS, resolve_parameters
from truck_crane.signals import INPUTS, OUTPUTS

__all__ = ["ROOT", "default_fmu_path", "fmu_is_stale", "ensure_fmu", "input_table",
           "run_scenario_fmu", "CraneFmu", "FmuRunError", "FmuFileError", "check_crane_fmu",
           "check_reached_stop"]

ROOT = Path(__file__).resolve().parents[2]          # repository (editable install)
PACKAGES_DIR = Path(__file__).resolve().parents[1]   # fmu_src/ or site-packages/
SOURCE_DIRS = (PACKAGES_DIR / "truck_crane", PACKAGES_DIR / "crane_fmi")
SOURCE_SUFFIXES = {".py", ".toml", ".c", ".h", ".json"}
OUT_NAMES = [s.name for s in OUTPUTS]


class FmuRunError(RuntimeError):
    """An FMU run that did not reach its stop time (the message is the FMU's own)."""


def check_reached_stop(times, stop_time, messages=(), what="the FMU") -> None:
    """Raise :class:`FmuRunError` unless the last of ``times`` is ``stop_time``.

    ``fmpy.simulate_fmu`` returns the rows up to a refused step without an error (an
    FMU that discards a step with terminated = true ends the loop), so every caller
    checks this.  ``messages``: the FMU's error messages, the first is quoted.
    """
    last = float(times[-1]) if len(times) else math.nan
    if len(times) and math.isclose(last, stop_time, rel_tol=1e-9, abs_tol=1e-9):
        return
    cause = next(iter(messages), "no message from the FMU")
    raise FmuRunError(f"{what} stopped at t = {last:g} s of {stop_time:g} s: {cause}")


# Undo what loading or building a pythonfmu FMU does to sys.modules (a pythonfmu 0.7.0
# workaround: crane_fmi.pythonfmu_compat says which behaviour it answers).
project_modules_kept = pythonfmu_compat.project_modules_kept


def default_fmu_path() -> Path:
    """``dist/TruckCrane.fmu`` (:func:`crane_cosim.shipped.default_dist`)."""
    from .shipped import default_dist
    return default_dist() / "TruckCrane.fmu"


def _sources():
    for d in SOURCE_DIRS:
        for p in d.rglob("*"):
            if p.suffix in SOURCE_SUFFIXES and "__pycache__" not in p.parts and p.is_file():
                yield p


def fmu_is_stale(fmu: Path) -> bool:
    """True if ``fmu`` is missing or older than any source it is built from."""
    fmu = Path(fmu)
    if not fmu.exists():
        return True
    built = fmu.stat().st_mtime
    return any(p.stat().st_mtime > built for p in _sources())


def build_fmus(dest=None, only=("TruckCrane",), verbose=False, log=print) -> list:
    """Build ``only`` (FMU or SSP system names) into ``dest`` with :mod:`crane_cosim.build`."""
    from .build import build

    with project_modules_kept():
        return build(dest, only, verbose=verbose, log=log)


def ensure_fmu(path=None, log=print, verbose=False) -> Path:
    """The TruckCrane FMU at ``path`` (default dist/), built first if missing or stale
    (one ``log`` line; ``verbose`` lists its contents).

    An explicit ``path`` outside the default dist/ is used as it is.
    """
    path = Path(path) if path else default_fmu_path()
    if path.resolve() != default_fmu_path().resolve():
        if not path.exists():
            raise FileNotFoundError(f"{path}: no such FMU")
        check_crane_fmu(path)
        return path
    if fmu_is_stale(path):
        build_fmus(path.parent, log=log, verbose=verbose)
    return path


class FmuFileError(ValueError):
    """A file given as the TruckCrane FMU that is not one."""


def check_crane_fmu(path) -> None:
    """Raise :class:`FmuFileError` unless ``path`` is a TruckCrane co-simulation FMU."""
    import zipfile
    from fmpy import read_model_description

    path = Path(path)
    if not path.is_file():
        raise FmuFileError(f"{path}: not a file (an FMU is a zip archive)")
    if not zipfile.is_zipfile(path):
        raise FmuFileError(f"{path}: not an FMU (not a zip archive)")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:            # no or malformed modelDescription.xml
        raise FmuFileError(f"{path}: not an FMU ({type(exc).__name__}: {exc})") from None
    if md.coSimulation is None or md.coSimulation.modelIdentifier != "TruckCrane":
        raise FmuFileError(f"{path}: the FMU {md.modelName!r}, not the TruckCrane co-simulation FMU")


def input_table(scenario) -> np.ndarray | None:
    """fmpy input signals: every input sampled at t_k = k * output_interval.

    Sampling on the output grid gives the FMU exactly the values that
    :func:`truck_crane.api.run_scenario` applies at the start of each step; inputs
    without a command are held at 0 (their start value).
    """
    h = scenario.output_interval
    n = int(round(scenario.duration / h))
    t = np.arange(n + 1) * h
    names = [s.name for s in INPUTS]
    table = np.zeros(n + 1, dtype=[("time", float)] + [(name, float) for name in names])
    table["time"] = t
    for name in scenario.commands:
        p = scenario.commands[name]
        table[name] = [p(tk) for tk in t] if callable(p) else float(p)
    return table


def start_values(parameters: dict) -> dict:
    """FMU start values (typed) of the scenario's parameter overrides, validated."""
    resolve_parameters(parameters)          # ParameterError with name and range
    return {k: int(v) if PARAMETERS[k].type == "Integer" else float(v) for k, v in parameters.items()}


class CraneFmu:
    """One extracted, instantiated TruckCrane FMU, reused across runs.

    Parameters
    ----------
    fmu_path : path-like
    name : str
        Instance name.
    """

    def __init__(self, fmu_path, name="crane"):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.fmu_path = str(fmu_path)
        self.md = read_model_description(self.fmu_path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self._dir = extract(self.fmu_path)
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self._dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.messages = []          # (status, text) the FMU logged since the last reset
        self._callbacks = _callbacks(self.messages)
        with project_modules_kept():
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.runs = 0
        self._fresh = True
        self._real_out = [self.vr[s.name] for s in OUTPUTS if s.type == "Real"]
        self._bool_out = [self.vr[s.name] for s in OUTPUTS if s.type == "Boolean"]
        self._order = np.argsort([i for i, s in enumerate(OUTPUTS) if s.type == "Real"]
                                 + [i for i, s in enumerate(OUTPUTS) if s.type == "Boolean"])
        atexit.register(self.close)

    def errors(self) -> list:
        """Messages the FMU logged with status error or worse since the last reset."""
        return [text for status, text in self.messages if status >= 3]

    def reset(self):
        """fmi2Reset unless the instance is fresh."""
        self.messages.clear()
        if not self._fresh:
            with project_modules_kept():
                self.slave.reset()
        self._fresh = False
        self.runs += 1

    def initialize(self, parameters: dict):
        """Reset, set the parameters (start values) and initialize at t = 0."""
        self.reset()
        s = self.slave
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for name, value in start_values(parameters).items():
            if isinstance(value, int):
                s.setInteger([self.vr[name]], [value])
            else:
                s.setReal([self.vr[name]], [value])
        s.exitInitializationMode()

    def outputs(self) -> np.ndarray:
        """All outputs in ``truck_crane.signals.OUTPUTS`` order (Booleans as 0.0/1.0)."""
        values = list(self.slave.getReal(self._real_out)) + [float(b) for b in self.slave.getBoolean(self._bool_out)]
        return np.asarray(values, dtype=float)[self._order]

    def simulate(self, scenario, on_row=None, progress=None, interrupt=None) -> np.ndarray:
        """:func:`run_scenario_fmu` on this instance."""
        from fmpy import simulate_fmu

        self.reset()
        h = scenario.output_interval
        n = int(round(scenario.duration / h))
        start = start_values(scenario.parameters)
        seen = [0]
        last_time = [-math.inf]

        def emit_rows(recorder):
            for row in recorder.rows[seen[0]:]:
                if row[0] > last_time[0]:       # fmpy repeats the last time after a refused step
                    last_time[0] = row[0]
                    if on_row is not None:
                        on_row(_reorder(row, recorder))
            seen[0] = len(recorder.rows)

        def step_finished(time, recorder):
            emit_rows(recorder)
            if progress is not None:
                progress.update(1)
            return not (interrupt is not None and interrupt.pending)   # stop between steps

        result = simulate_fmu(self.fmu_path, model_description=self.md, fmu_instance=self.slave,
                              start_time=0.0, stop_time=n * h, output_interval=h, step_size=h,
                              start_values=start, input=input_table(scenario), output=OUT_NAMES,
                              step_finished=step_finished, terminate=True)
        keep = np.concatenate(([True], np.diff(result["time"]) > 0)) if len(result) else []
        result = result[keep]
        out = np.empty(len(result), dtype=result_dtype())
        for name in out.dtype.names:
            out[name] = result[name].astype(float)
        if on_row is not None and seen[0] == 0 and len(out):      # no steps taken
            on_row(list(out.view(float).reshape(len(out), -1)[0]))
        if interrupt is not None:
            interrupt.check()
        check_reached_stop(out["time"], n * h, self.errors(), what=f"the TruckCrane FMU ({scenario.name})")
        return out

    def close(self):
        """fmi2FreeInstance (no dlclose) and remove the extracted files."""
        if self.slave is not None:
            try:
                self.slave.fmi2FreeInstance(self.slave.component)
            finally:
                self.slave = None
                shutil.rmtree(self._dir, ignore_errors=True)


def _reorder(row, recorder):
    index = getattr(recorder, "_crane_index", None)
    if index is None:
        index = recorder._crane_index = {c[0]: i for i, c in enumerate(recorder.cols)}
    return [float(row[0])] + [float(row[index[n]]) for n in OUT_NAMES]


def _callbacks(messages):
    """fmi2CallbackFunctions whose logger appends (status, text) to ``messages``."""
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(
        lambda env, name, status, category, text: messages.append(
            (status, text.decode("utf-8", "replace") if text else "")))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


def run_scenario_fmu(scenario, fmu_path, on_row=None, progress=None, interrupt=None) -> np.ndarray:
    """Simulate ``scenario`` through the TruckCrane FMU with fmpy.simulate_fmu.

    Parameters
    ----------
    scenario : truck_crane.api.Scenario
    fmu_path : path-like
    on_row : callable, optional
        Called with each output row (time first, then OUTPUTS order) as it is recorded.
    progress : tqdm-like, optional
        ``update(1)`` per communication step.
    interrupt : crane_cosim.interrupts.DeferredInterrupt, optional
        Checked after every step: a pending Ctrl-C ends the run between steps.

    Raises
    ------
    FmuRunError
        The run ended before the stop time (the FMU refused a parameter or a step).

    Returns
    -------
    numpy structured array
        Same fields as :func:`truck_crane.api.run_scenario`.
    """
    if not (scenario.output_interval > 0 and math.isfinite(scenario.duration)):
        raise ValueError("output_interval must be positive")
    fmu = CraneFmu(fmu_path, name=scenario.name)
    try:
        return fmu.simulate(scenario, on_row=on_row, progress=progress, interrupt=interrupt)
    finally:
        fmu.close()
