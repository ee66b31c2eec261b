"""Running an SSP package: time grid, engines, CSV, progress, interruption.

:func:`run_ssp` is the entry point used by the command line.  The time grid
is exact, :math:`t_k = t_0 + k h` for :math:`k = 0 \\dots n` with
:math:`n = (t_{stop} - t_0)/h` (which must be a whole number); time is never
accumulated.  The loop, the recorder, the Ctrl-C handler and the CSV writer are
the package's one set (:mod:`crane_cosim.drive`, :mod:`crane_cosim.interrupts`,
:mod:`crane_cosim.results_csv`).
"""

from tqdm import tqdm

from ..drive import GridError, Recorder, TimeGrid, drive
from ..interrupts import DeferredInterrupt
from ..results_csv import CsvWriter
from . import engine_process
from .columns import result_columns, result_dtype
from .errors import SSPError, SimulationInterrupted
from .masters import MASTERS, FixedStepMaster
from .ssd_reader import open_package
from .validation import plan_system

ENGINES = ("fmpy", "ecos", "libcosim")
PROGRESS_MIN_STEPS = 500
"""Runs with fewer macro steps than this show no progress bar."""


def time_grid(start_time, stop_time, step_size):
    """The exact grid from ``start_time`` to ``stop_time``, :class:`SSPError` if there is none.

    Returns
    -------
    crane_cosim.drive.TimeGrid
    """
    try:
        return TimeGrid.spanning(start_time, stop_time, step_size)
    except GridError as error:
        raise SSPError(str(error)) from None


def _make_engine(engine, plan, columns, master, step_size, path, variant):
    recorded = [name for name, _ in columns]
    if engine == "fmpy":
        return FixedStepMaster(plan, recorded, master)
    if engine in ("ecos", "libcosim") and master != "jacobi":
        raise SSPError(f"the {'Ecos' if engine == 'ecos' else 'libcosim'} engine has only a Jacobi master "
                       f"(fixed_step_algorithm), not {master!r}")
    if engine in ("ecos", "libcosim") and engine_process.SUPPORTED:
        # a crash of the engine (or of an FMU inside it) ends the child, not this run
        return engine_process.EngineProcess(engine, path, plan.structure.directory, variant, plan.parameter_set,
                                            recorded, step_size)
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
        completed step.  Ecos and libcosim run in a child process
        (:mod:`~crane_cosim.ssp.engine_process`): an engine that crashes raises
        :class:`~crane_cosim.ssp.engine_process.EngineCrashed` naming the
        engine and the signal.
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
    grid = time_grid(start_time, stop_time, step_size)
    columns = result_columns(plan, variables)
    names = [name for name, _ in columns]
    simulation = _make_engine(engine, plan, columns, master, step_size, path, variant)

    def read():
        values = simulation.read_recorded()
        return [values[name] for name in names]

    recorder = Recorder(read, result_dtype(columns))
    writer = None
    try:
        if output is not None:
            writer = CsvWriter(output, ["time"] + names, types=["Real"] + [t for _, t in columns], number=repr)
            recorder.sink = writer.write
        with DeferredInterrupt() as interrupt, tqdm(total=grid.steps, unit="step", leave=False,
                                                    disable=not progress or grid.steps < PROGRESS_MIN_STEPS) as bar:
            simulation.initialize(start_time, stop_time)
            # the grid time t_k and the constant step h (as Ecos steps): both engines
            # then hand every FMU the same step sizes, bit for bit
            drive(simulation, grid, recorder, interrupt=interrupt, progress=bar)
    except KeyboardInterrupt:
        rows = recorder.rows
        raise SimulationInterrupted(rows[-1][0] if rows else start_time, len(rows), output) from None
    finally:
        if writer is not None:
            writer.close()
        simulation.close()
    closing_error = getattr(simulation, "closing_error", None)
    if closing_error is not None:           # the run is complete, its CSV written
        raise closing_error
    return recorder.result()
