"""Running an SSP package: time grid, engines, CSV, progress, interruption.

:func:`run_ssp` is the entry point used by the command line.  The time grid
is exact, :math:`t_k = t_0 + k h` for :math:`k = 0 \\dots n` with
:math:`n = (t_{stop} - t_0)/h` (which must be a whole number); time is never
accumulated.
"""

import math
import signal
import threading

from tqdm import tqdm

from .csv_output import CsvResultWriter, result_columns
from .errors import SSPError, SimulationInterrupted
from .masters import MASTERS, FixedStepMaster
from .ssd_reader import open_package
from .validation import plan_system

ENGINES = ("fmpy", "ecos", "libcosim")
PROGRESS_MIN_STEPS = 500
"""Runs with fewer macro steps than this show no progress bar."""


#: most communication steps of one run
MAX_STEPS = 10_000_000


def time_grid(start_time, stop_time, step_size):
    """Number of steps and the function giving :math:`t_k` on the exact grid.

    Parameters
    ----------
    start_time, stop_time, step_size : float

    Returns
    -------
    n_steps : int
    time_at : callable
        ``time_at(k) = start_time + k * step_size``.
    """
    if not (step_size and step_size > 0 and math.isfinite(step_size)):
        raise SSPError(f"step size {step_size!r} must be positive and finite")
    if stop_time is None or not math.isfinite(stop_time) or stop_time <= start_time:
        raise SSPError(f"stop time {stop_time!r} must be finite and greater than the start time {start_time!r}")
    ratio = (stop_time - start_time) / step_size
    if ratio > MAX_STEPS:      # every step's row is kept in memory
        raise SSPError(f"{ratio:.3g} steps of {step_size!r} s to {stop_time!r} s; at most {MAX_STEPS:.0e}")
    n_steps = round(ratio)
    if abs(ratio - n_steps) > 1e-9 * max(1.0, ratio):
        raise SSPError(f"stop time {stop_time!r} is not start time {start_time!r} plus a whole number "
                       f"of steps of {step_size!r}")
    return n_steps, lambda k: start_time + k * step_size


class _InterruptFlag:
    """SIGINT handler that asks the loop to stop between two steps."""

    def __init__(self):
        self.raised = False
        self._previous = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame):
        self.raised = True

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


def _make_engine(engine, plan, columns, master, step_size, path):
    recorded = [name for name, _ in columns]
    if engine == "fmpy":
        return FixedStepMaster(plan, recorded, master)
    if engine in ("ecos", "libcosim") and master != "jacobi":
        raise SSPError(f"the {'Ecos' if engine == 'ecos' else 'libcosim'} engine has only a Jacobi master "
                       f"(fixed_step_algorithm), not {master!r}")
    if engine == "ecos":
        from .ecos_engine import EcosEngine
        return EcosEngine(plan, recorded, step_size)
    if engine == "libcosim":
        from .libcosim_engine import LibcosimEngine
        return LibcosimEngine(plan, recorded, step_size, path)
    raise SSPError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")


def run_ssp(path, engine="fmpy", master="jacobi", step=None, stop=None, parameter_set=None,
            output=None, variables=None, progress=True, variant=None):
    """Simulate an SSP 1.0 package.

    Parameters
    ----------
    path : path-like
        A ``.ssp`` archive or an unpacked package directory.
    engine : {'fmpy', 'ecos', 'libcosim'}
        ``'fmpy'``: this package's masters on fmpy's FMU2Slave;
        ``'ecos'``: the Ecos co-simulation engine (ecospy), reading the package
        as written where Ecos 0.7 reads it as the runner does, else a copy it
        parses so; ``'libcosim'``: libcosim (libcosimpy) reading the package as
        written (other packages are refused with the reason).
    master : {'jacobi', 'gauss-seidel'}
        Coupling algorithm (Ecos, libcosim: Jacobi only).
    step : float, optional
        Macro step size [s]; default from the package's step-size annotation.
    stop : float, optional
        Stop time [s]; default ``ssd:DefaultExperiment/@stopTime``.
    parameter_set : str, optional
        Apply only bindings of the ``ssv:ParameterSet`` with this name.
    output : path-like, optional
        CSV file, written row by row.
    variables : sequence of str, optional
        Extra ``'Component.variable'`` names to record.
    progress : bool
        Show a tqdm progress bar for runs of many steps.
    variant : str, optional
        Run the variant ``<variant>.ssd`` of the package instead of
        SystemStructure.ssd.

    Returns
    -------
    numpy.ndarray
        Structured array with ``time`` and one field per recorded column.

    Raises
    ------
    SSPError
        For a malformed package or inconsistent settings.
    SimulationInterrupted
        On Ctrl-C; the CSV then holds every completed step.
    RuntimeError
        When an FMU or the engine fails during the run (the message quotes the
        FMU's own log message where it gave one); the CSV holds every
        completed step.
    """
    if master not in MASTERS:
        raise SSPError(f"unknown master {master!r}; choose one of {', '.join(MASTERS)}")
    structure = open_package(path, variant)
    plan = plan_system(structure, parameter_set)
    experiment = structure.default_experiment
    start_time = experiment.start_time
    step_size = step if step is not None else experiment.step_size
    stop_time = stop if stop is not None else experiment.stop_time
    if step_size is None:
        raise SSPError("no step size: give one or annotate ssd:DefaultExperiment with stepSize")
    n_steps, time_at = time_grid(start_time, stop_time, step_size)
    columns = result_columns(plan, variables)
    simulation = _make_engine(engine, plan, columns, master, step_size, path)
    writer = None
    try:
        writer = CsvResultWriter(columns, output)
        with _InterruptFlag() as interrupt, tqdm(total=n_steps, disable=not progress or n_steps < PROGRESS_MIN_STEPS,
                                                 unit="step", leave=False) as bar:
            writer.write(start_time, simulation.initialize(start_time, stop_time))
            for k in range(n_steps):
                if interrupt.raised:
                    raise KeyboardInterrupt
                time = time_at(k)
                # the grid time t_k and the constant step h (as Ecos steps): both engines
                # then hand every FMU the same step sizes, bit for bit
                writer.write(time_at(k + 1), simulation.step(time, step_size))
                bar.update()
    except KeyboardInterrupt:
        writer.close()
        raise SimulationInterrupted(writer.rows[-1][0] if writer.rows else start_time,
                                    len(writer.rows), output) from None
    finally:
        if writer is not None:
            writer.close()
        simulation.close()
    return writer.to_array()
