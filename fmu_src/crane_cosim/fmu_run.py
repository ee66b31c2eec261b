"""Scenarios through the TruckCrane FMU: built when stale, run on the package's engine.

:class:`CraneFmu` is one TruckCrane :class:`~crane_cosim.fmu_session.FmuSession`
kept for many runs (``fmi2Reset`` between them), as the sweep workers do;
:meth:`CraneFmu.simulate` drives it over a scenario's output grid with
:func:`crane_cosim.drive.drive` (the scenario's command profiles set before each
step, every output recorded after it) and returns the same structured array as
:func:`truck_crane.api.run_scenario`.  :func:`run_scenario_fmu` is one such run.
"""
from __future__ import annotations

import atexit
import math
from pathlib import Path

import numpy as np

from crane_fmi import pythonfmu_compat
from truck_crane.api import result_dtype
from truck_crane.parameters import PARAMETERS, resolve_parameters
from truck_crane.signals import INPUTS, OUTPUTS

from .drive import FmuRunError, Recorder, SignalInputs, TimeGrid, drive, stopped_early
from .fmu_session import FmuRefused, FmuSession
from .staleness import fmu_is_stale, stale_reason

__all__ = ["ROOT", "default_fmu_path", "fmu_is_stale", "ensure_fmu", "input_table",
           "run_scenario_fmu", "CraneFmu", "FmuRunError", "FmuFileError", "check_crane_fmu",
           "project_modules_kept"]

ROOT = Path(__file__).resolve().parents[2]          # repository (editable install)
OUT_NAMES = [s.name for s in OUTPUTS]


# Undo what loading or building a pythonfmu FMU does to sys.modules (a pythonfmu 0.7.0
# workaround: crane_fmi.pythonfmu_compat says which behaviour it answers).
project_modules_kept = pythonfmu_compat.project_modules_kept


def default_fmu_path() -> Path:
    """``dist/TruckCrane.fmu`` (:func:`crane_cosim.shipped.default_dist`)."""
    from .shipped import default_dist
    return default_dist() / "TruckCrane.fmu"


def build_fmus(dest=None, only=("TruckCrane",), verbose=False, log=print) -> list:
    """Build ``only`` (FMU or SSP system names) into ``dest`` with :mod:`crane_cosim.build`."""
    from .build import build

    with project_modules_kept():
        return build(dest, only, verbose=verbose, log=log)


def ensure_fmu(path=None, log=print, verbose=False) -> Path:
    """The TruckCrane FMU at ``path`` (default dist/), built first if missing or stale
    (:mod:`crane_cosim.staleness`; one ``log`` line; ``verbose`` lists its contents).

    An explicit ``path`` outside the default dist/ is used as it is.
    """
    path = Path(path) if path else default_fmu_path()
    if path.resolve() != default_fmu_path().resolve():
        if not path.exists():
            raise FileNotFoundError(f"{path}: no such FMU")
        check_crane_fmu(path)
        return path
    reason = stale_reason(path)
    if reason is not None:
        if verbose:
            log(f"{path}: {reason}, building it")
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


def scenario_inputs(scenario) -> dict:
    """Every input as a function of time: the scenario's command, else held at 0 (its
    start value), so the FMU gets at the start of each step what
    :func:`truck_crane.api.run_scenario` applies there (and refuses what it refuses)."""
    names = {s.name for s in INPUTS}
    for name in scenario.commands:
        if name not in names:
            raise ValueError(f"command {name!r} is not an input; inputs: {sorted(names)}")
    return {s.name: scenario.commands.get(s.name, 0.0) for s in INPUTS}


def input_table(scenario) -> np.ndarray:
    """:func:`scenario_inputs` sampled at t_k = k * output_interval, as an fmpy input table
    (for ``fmpy.simulate_fmu`` outside this package: the benchmarks)."""
    h = scenario.output_interval
    n = int(round(scenario.duration / h))
    t = np.arange(n + 1) * h
    signals = scenario_inputs(scenario)
    table = np.zeros(n + 1, dtype=[("time", float)] + [(name, float) for name in signals])
    table["time"] = t
    for name, p in signals.items():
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
        self.fmu_path = str(fmu_path)
        self.session = FmuSession(self.fmu_path, name)
        try:
            self.session.instantiate()
        except BaseException:
            self.session.close()
            raise
        self.runs = 0
        self._fresh = True
        self._read_outputs = self.session.reader(OUT_NAMES)     # Booleans as 0.0/1.0
        atexit.register(self.close)

    def reset(self):
        """fmi2Reset unless the instance is fresh."""
        if self._fresh:
            self.session.messages.clear()
        else:
            self.session.reset()
        self._fresh = False
        self.runs += 1

    def initialize(self, parameters: dict, inputs=None):
        """Reset, set the parameters (start values) and ``inputs`` at t = 0, initialize."""
        self.reset()
        session = self.session
        session.setup_experiment(0.0)
        session.enter_initialization_mode()
        session.set(start_values(parameters))
        if inputs is not None:
            inputs.apply(0.0)
        session.exit_initialization_mode()

    def simulate(self, scenario, on_row=None, progress=None, interrupt=None) -> np.ndarray:
        """:func:`run_scenario_fmu` on this instance."""
        h = scenario.output_interval
        grid = TimeGrid(0.0, h, int(round(scenario.duration / h)))
        inputs = SignalInputs(self.session, scenario_inputs(scenario))
        recorder = Recorder(self._read_outputs, result_dtype(), sink=on_row)
        try:
            self.initialize(scenario.parameters, inputs)
            drive(self.session, grid, recorder, inputs, interrupt=interrupt, progress=progress)
        except FmuRefused as refused:
            raise stopped_early(f"the TruckCrane FMU ({scenario.name})", refused, grid) from None
        return recorder.result()

    def close(self):
        """fmi2FreeInstance (no dlclose) and remove the extracted files."""
        if self.session is not None:
            try:
                self.session.close()
            finally:
                self.session = None


def run_scenario_fmu(scenario, fmu_path, on_row=None, progress=None, interrupt=None) -> np.ndarray:
    """Simulate ``scenario`` through the TruckCrane FMU.

    Parameters
    ----------
    scenario : truck_crane.api.Scenario
    fmu_path : path-like
    on_row : callable, optional
        Called with each output row (time first, then OUTPUTS order) as it is recorded.
    progress : tqdm-like, optional
        ``update(1)`` per communication step.
    interrupt : crane_cosim.interrupts.DeferredInterrupt, optional
        Checked before every step: a pending Ctrl-C ends the run between steps.

    Raises
    ------
    FmuRunError
        The run ended before the stop time (the FMU refused a parameter or a step);
        the message is the FMU's own.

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
