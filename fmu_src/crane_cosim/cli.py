"""The ``truck-crane`` command line (also ``python -m crane_cosim``).

Verbs: ``demo``, ``run``, ``sweep``, ``plot``, ``build``, ``chart``, ``animate``,
``params`` (the parameter table) and ``ssp`` (the SSP runner,
:func:`crane_cosim.ssp.main_ssp`); ``--version``.  Exit status: 0 success, 2 bad input (scenario
file, parameter, options; one ``error:`` line on stderr), 1 a failure during a run,
130 interrupted (the CSV holds every completed row).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from crane_fmi.pythonfmu_compat import UnsupportedPythonfmu
from truck_crane import scenarios
from truck_crane.api import result_dtype, run_scenario
from truck_crane.parameters import ParameterError, resolve_parameters
from truck_crane.simulator import SimulationError
from truck_crane.statics import EquilibriumError

from . import animate as animate_module
from . import build as build_module
from . import chart as chart_module
from . import params_cmd
from . import scenario_files
from . import sweep as sweep_module
from .fmu_run import FmuFileError, FmuRunError, ensure_fmu, run_scenario_fmu
from .interrupts import DeferredInterrupt
from .plots import RECORDED_PLOT, RESULT_PLOTS, has_crane_plots, plot_result
from .results_csv import CsvWriteError, CsvWriter, output_units, read_csv
from .scenario_files import ScenarioFileError, load_scenario
from .summary import summarize
from .sweep import SweepError

# (imports stay at module level: loading a pythonfmu FMU in this process swaps the
# truck_crane modules in sys.modules for the FMU's bundled copies, so a late import
# could pick up a copy whose folder is already deleted)

__all__ = ["main", "build_parser"]

from .shipped import scenario_dir


class UsageError(Exception):
    """Bad command-line input: reported as one line, exit status 2."""


def _progress(total, desc, enabled=True):
    from tqdm import tqdm

    # shown only for runs longer than about a second
    return tqdm(total=total, desc=desc, unit="step", delay=1.0, disable=not enabled,
                file=sys.stderr, leave=False)


def _add_fmu_option(p):
    p.add_argument("--fmu", metavar="FILE.fmu",
                   help="TruckCrane FMU to use (default: dist/TruckCrane.fmu, built when missing or stale)")


def version() -> str:
    """The installed distribution's version (``truck-crane-fmu``), from its metadata."""
    from importlib.metadata import PackageNotFoundError, version as dist_version
    try:
        return dist_version("truck-crane-fmu")
    except PackageNotFoundError:       # run from a source tree without an install
        return "unknown (not installed)"


#: the scenario format, as ``run --help`` shows it: the module's own description (its
#: example, or the whole text if the docstring's layout changes)
SCENARIO_FORMAT = ((scenario_files.__doc__ or "").partition("Format (all values SI)::")[2]
                   or (scenario_files.__doc__ or "")).partition("A repeated time")[0].rstrip()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="truck-crane",
        description="Truck-crane dynamics (Mijailovic, AD-16) as an FMU: demo, scenario runs, "
                    "stability sweeps, plots, FMU builds and SSP systems.")
    parser.add_argument("--version", action="version",
                        version=f"truck-crane {version()} (Python {sys.version.split()[0]})")
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB")

    demo = verbs.add_parser("demo", help="build the FMU if needed and run the Table 1 case 1 lift through it",
                            description="Build dist/TruckCrane.fmu if needed, run the default lift (paper "
                                        "Table 1 case 1: 3 t, hoist 0.25 m/s) through the FMU with fmpy, "
                                        "write result.csv and PNG plots, print a summary.")
    demo.add_argument("--out", default="out", help="output folder (default: ./out)")
    _add_fmu_option(demo)
    demo.add_argument("--no-progress", action="store_true", help="no progress bar")
    demo.add_argument("-v", "--verbose", action="store_true", help="list the FMU's contents when it is built")

    run = verbs.add_parser("run", help="run a scenario file (TOML)",
                           formatter_class=argparse.RawDescriptionHelpFormatter,
                           description="Run a scenario TOML file. A bare name such as table1_case3 is a "
                                       "shipped scenario (the shipped files are examples: "
                                       f"{scenario_dir()}).",
                           epilog="scenario file format (all values SI):\n" + SCENARIO_FORMAT
                                  + "\n\nparameter names, units and ranges: truck-crane params [PATTERN];"
                                    "\ninputs for [commands]: truck-crane params --kind input")
    run.add_argument("scenario", metavar="SCENARIO", help="a scenario TOML file or a shipped scenario's name")
    run.add_argument("--out", default="out", help="output folder (default: ./out)")
    run.add_argument("--engine", choices=("api", "fmu"), default="api",
                     help="api: truck_crane.api in-process (default); fmu: the TruckCrane FMU via fmpy")
    run.add_argument("--no-plots", action="store_true", help="write the CSV only")
    _add_fmu_option(run)
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("-v", "--verbose", action="store_true", help="list the FMU's contents when it is built")

    sweep = verbs.add_parser("sweep", help="static and dynamic stability over a grid of configurations",
                             description="For every case of the grid: static support loads, tipping load, "
                                         "rated load and the minimum support load during a slack-rope lift "
                                         "through the FMU; on dask.distributed.")
    sweep_module.add_arguments(sweep)
    _add_fmu_option(sweep)

    plot = verbs.add_parser("plot", help="PNG plots of a result CSV (ours, fmpy's or the SSP runner's)",
                            description="Plot support loads, boom deflection, load sway, rope force, "
                                        "stability margin and ground pressure from a result CSV: of demo "
                                        "or run, of fmpy (simulate --output-file) or of ssp run (the "
                                        "crane component's columns). Plots whose columns are missing "
                                        "are skipped.")
    plot.add_argument("csv", metavar="RESULT.csv")
    plot.add_argument("--out", help="output folder (default: the CSV's folder)")

    build = verbs.add_parser("build", help="build the three FMUs and the SSP packages into dist/",
                             description="Build TruckCrane.fmu, LuffHydraulics.fmu, CraneController.fmu "
                                         "and the SSP packages (luff_hydraulics.ssp, load_limiter.ssp, "
                                         "tyres.ssp) into dist/ (or --dest), and their standalone "
                                         "flavour into dist/standalone/.")
    build_module.add_arguments(build)

    chart = verbs.add_parser("chart", help="rated-load chart: capacity over radius per boom length, outriggers and tyres",
                             description="Rated capacity over working radius for each boom length, on "
                                         "outriggers and on tyres, as chart.csv and chart.png. Rule: "
                                         + chart_module.RULE_SOURCE + " (options change the percentages); "
                                         "least stable of boom over rear, side and front; stability only.")
    chart_module.add_arguments(chart)

    anim = verbs.add_parser("animate", help="animated GIF (and MP4 with ffmpeg) of a result: side and top view",
                            description="Animate a result CSV: chassis, supports with load bars, deflected "
                                        "boom, rope and load, side and top view, drawn from the result's "
                                        "q[0]..q[17]. GIF (matplotlib + Pillow); also MP4 where ffmpeg is "
                                        "on PATH.")
    animate_module.add_arguments(anim)

    params = verbs.add_parser("params", help="the parameters: name, value, unit, range, description",
                              description="Print the parameters a scenario's [parameters] (and the FMU) "
                                          "accept: name, default value, unit, allowed range and "
                                          "description, from the FMU's variable table.")
    params_cmd.add_arguments(params)

    verbs.add_parser("ssp", help="SSP packages: ssp run FILE.ssp|NAME ..., ssp check FILE.ssp (see ssp --help)",
                     add_help=False)
    return parser


# ------------------------------------------------------------------------ verbs
def _resolve_scenario_path(text: str) -> Path:
    """A scenario file, or the name of a shipped scenario (``table1_case1``).

    An existing file is always that file. A bare name (no suffix, no folder) of a
    shipped scenario is the shipped file, also where the working directory has a
    folder of that name (an earlier run's ``--out table1_case1``, say): a folder is
    never a scenario, so a note line names the file used instead of an error."""
    path = Path(text)
    if path.is_file():
        return path
    bare = path.suffix == "" and len(path.parts) == 1
    shipped = scenario_dir() / f"{text}.toml"
    if bare and shipped.is_file():
        if path.exists():
            print(f"note: {text}: the shipped scenario {shipped} (./{text} is a folder, not a scenario file)",
                  file=sys.stderr)
        return shipped
    if path.is_dir():
        raise UsageError(f"{text}: a folder, not a scenario file")
    if bare:
        names = sorted(p.stem for p in scenario_dir().glob("*.toml"))
        raise UsageError(f"{text}: no such scenario file or shipped scenario (shipped: {', '.join(names)})")
    return path


#: what a run writes beside result.csv (and its units file): its plots and, from
#: ``animate``, its animation; an earlier run's are removed when a run replaces it
RUN_FILES = tuple(f"{stem}.png" for stem in (*RESULT_PLOTS, RECORDED_PLOT)) + ("result.gif", "result.mp4")


def _written(writer) -> str:
    """Rows and file on disk, and the earlier run's files replaced (for one message line)."""
    note = writer.replaced_note()
    return writer.written() + (f"; {note}" if note else "")


def run_to_csv(scenario, out_dir: Path, engine: str, fmu=None, progress=True, verbose=False):
    """Simulate ``scenario`` writing ``out_dir/result.csv`` row by row (atomically: an
    earlier run's files stay until the first row); returns (result, csv writer)."""
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--out {out_dir}: a file, not a folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = out_dir / "result.csv"
    names = list(result_dtype().names)
    n = int(round(scenario.duration / scenario.output_interval))
    if engine == "fmu":
        resolve_parameters(scenario.parameters)           # one-line ParameterError before the build
        fmu = ensure_fmu(fmu, log=lambda m: print(m, file=sys.stderr), verbose=verbose)
    with CsvWriter(csv_path, names, output_units(), replaces=RUN_FILES) as writer, \
            DeferredInterrupt() as interrupt:
        bar = _progress(n, scenario.name, progress)

        def on_row(row):                 # a whole row written, then Ctrl-C may end the run
            writer.write(row)
            interrupt.check()

        try:
            if engine == "fmu":
                result = run_scenario_fmu(scenario, fmu, on_row=writer.write, progress=bar,
                                          interrupt=interrupt)
            else:
                result = run_scenario(scenario, on_row=on_row, progress=lambda total: bar)
        except KeyboardInterrupt:
            interrupt.pending = False
            raise _Interrupted(_written(writer)) from None
        except (FmuRunError, SimulationError, EquilibriumError) as exc:
            raise RunFailed(f"{exc} ({_written(writer)})") from None
        finally:
            bar.close()
    return result, writer


class RunFailed(Exception):
    """A run that did not reach its stop time: one line, exit status 1."""


class _Interrupted(Exception):
    """Ctrl-C during a run: one line naming what is on disk, exit status 130."""


def cmd_demo(args) -> int:


    t0 = time.perf_counter()
    out = Path(args.out)
    scenario = scenarios.table1_case(1)
    result, writer = run_to_csv(scenario, out, "fmu", args.fmu, not args.no_progress, args.verbose)
    print(f"demo: {scenario.description}, {scenario.duration:g} s through the TruckCrane FMU")
    pngs = _after_run(writer, lambda: _summary_and_plots(scenario, result, out))
    print(f"wrote {writer.path} and {len(pngs)} plots to {out}/ in {time.perf_counter() - t0:.1f} s")
    _print_replaced(writer)
    return 0


def _after_run(writer, make):
    """``make()`` (summary, plots) once the run's CSV is whole; a Ctrl-C there says so."""
    try:
        return make()
    except KeyboardInterrupt:
        raise _Interrupted(f"{writer.written()} (the whole run), not all plots") from None


def _print_replaced(writer) -> None:
    note = writer.replaced_note()
    if note:
        print(note)


def _summary_and_plots(scenario, result, out, plots=True) -> list:
    """Print the summary of ``result``; write its plots (flagged when statically unstable)."""
    s = summarize(result, scenario.parameters)
    for line in s.lines():
        print("  " + line)
    if not plots:
        return []
    p = resolve_parameters(scenario.parameters)
    warning = (f"STATICALLY UNSTABLE: load {s.load_mass / 1e3:g} t > tipping load {s.tipping_load / 1e3:.3f} t"
               if s.statically_unstable else "")
    # the drive windows marked come from the scenario's commands, each drive by its name
    return plot_result(result, out, title=scenario.name, hook_load=s.static_hook_load, warning=warning,
                       allowable_pressure=p["ground.allowable_pressure"], commands=scenario.commands)


def cmd_run(args) -> int:

    scenario = load_scenario(_resolve_scenario_path(args.scenario))
    out = Path(args.out)
    t0 = time.perf_counter()
    result, writer = run_to_csv(scenario, out, args.engine, args.fmu, not args.no_progress, args.verbose)
    print(f"{scenario.name}: {len(result)} rows, t = 0 .. {result['time'][-1]:g} s ({args.engine} engine)")
    pngs = _after_run(writer, lambda: _summary_and_plots(scenario, result, out, plots=not args.no_plots))
    print(f"wrote {writer.path}" + (f" and {len(pngs)} plots" if pngs else "")
          + f" in {time.perf_counter() - t0:.1f} s")
    _print_replaced(writer)
    return 0


def cmd_plot(args) -> int:

    path = Path(args.csv)
    if not path.is_file():
        raise UsageError(f"{path}: " + ("a directory, not a result CSV" if path.is_dir() else "no such file"))
    try:
        result = read_csv(path, crane_names=True)
        if "time" not in result.dtype.names:
            raise ValueError("no time column")
        if not has_crane_plots(result):      # plot every column under its own name
            result = read_csv(path)
        hanging = "load.on_ground" in result.dtype.names and result["load.on_ground"][0] < 0.5
        hook = float(result["rope.force"][0]) if hanging and "rope.force" in result.dtype.names else None
        pngs = plot_result(result, Path(args.out) if args.out else path.parent, title=path.stem,
                           hook_load=hook,
                           allowable_pressure=resolve_parameters({})["ground.allowable_pressure"])
    except (ValueError, KeyError, StopIteration) as exc:
        raise UsageError(f"{path}: cannot plot ({exc}); expected a result CSV of truck-crane, "
                         f"fmpy or the SSP runner") from None
    print("wrote " + ", ".join(str(p) for p in pngs))
    return 0


def cmd_build(args) -> int:

    return build_module.run(args)


def cmd_sweep(args) -> int:

    return sweep_module.main_sweep(args)


def cmd_animate(args) -> int:
    try:
        return animate_module.main_animate(
            args, lambda text: load_scenario(_resolve_scenario_path(text)).parameters)
    except ValueError as exc:
        if isinstance(exc, (ScenarioFileError, ParameterError)):
            raise
        raise UsageError(f"{args.csv}: cannot animate ({exc})") from None


def cmd_chart(args) -> int:
    return chart_module.main_chart(args)


VERBS = {"demo": cmd_demo, "run": cmd_run, "plot": cmd_plot, "build": cmd_build, "sweep": cmd_sweep,
         "chart": cmd_chart, "animate": cmd_animate, "params": params_cmd.main_params}


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "ssp":
        from .ssp import main_ssp
        return main_ssp(argv[1:])
    args = build_parser().parse_args(argv)


    try:
        return VERBS[args.verb](args)
    except (ScenarioFileError, ParameterError, SweepError, UsageError, FileNotFoundError,
            chart_module.ChartError, FmuFileError, params_cmd.ParamsError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (RunFailed, CsvWriteError, UnsupportedPythonfmu) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:            # disk full, file size limit, permissions: one line
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except _Interrupted as exc:
        print(f"interrupted: {exc}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
