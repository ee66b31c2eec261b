"""Command line of the SSP runner: ``ssp run FILE.ssp`` and ``ssp check FILE.ssp``.

Exit status: 0 on success, 2 for a malformed package or bad options
(``error: <message>`` on one line), 1 when an FMU fails during the run,
130 when interrupted (the CSV holds every completed step).
"""

import argparse
import sys
from pathlib import Path

from ..shipped import ShippedNameError, resolve_package
from .errors import SimulationInterrupted, SSPError
from .masters import MASTERS
from .runner import ENGINES, run_ssp


def build_parser():
    """The argparse parser of the ``ssp`` command."""
    parser = argparse.ArgumentParser(prog="truck-crane ssp", description="Run SSP 1.0 packages on fmpy, Ecos or libcosim.")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="simulate a .ssp archive or unpacked package directory")
    run.add_argument("package", help="FILE.ssp, a directory with SystemStructure.ssd, or the name of a "
                     "shipped package (luff_hydraulics, load_limiter, tyres: built by truck-crane build)")
    run.add_argument("--engine", choices=ENGINES, default="fmpy")
    run.add_argument("--master", choices=MASTERS, default="jacobi",
                     help="coupling algorithm; gauss-seidel steps components in ssd order")
    run.add_argument("--step", type=float, help="macro step size [s] (default: package annotation)")
    run.add_argument("--stop", type=float, help="stop time [s] (default: ssd:DefaultExperiment)")
    run.add_argument("--variant", help="run the variant NAME.ssd of the package instead of SystemStructure.ssd")
    run.add_argument("--parameter-set", help="apply only this ssv:ParameterSet")
    run.add_argument("--output", "-o", help="CSV result file (default: <system>.csv in the current folder, "
                     "<system> the package's file or folder name)")
    run.add_argument("--variable", action="append", dest="variables", metavar="COMPONENT.VARIABLE",
                     help="also record this variable (repeatable)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    check = commands.add_parser("check", help="validate a package without simulating")
    check.add_argument("package")
    check.add_argument("--variant")
    check.add_argument("--parameter-set")
    return parser


def default_output(package):
    """``<system>.csv`` in the current folder for ``<system>.ssp`` or a package folder."""
    path = Path(package)
    stem = path.resolve().name if path.is_dir() else path.stem
    return str(Path.cwd() / f"{stem}.csv")


def _check(arguments):
    from .ssd_reader import open_package
    from .validation import plan_system

    structure = open_package(arguments.package, arguments.variant)
    plan = plan_system(structure, arguments.parameter_set)
    variants = structure.variants()
    listed = f"; variants: {', '.join(variants)}" if variants else ""
    print(f"{arguments.package}: {len(plan.components)} components, {len(plan.connections)} connections{listed}: ok")


def main_ssp(argv=None):
    """Run the ``ssp`` command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status.
    """
    arguments = build_parser().parse_args(argv)
    try:
        arguments.package = resolve_package(arguments.package)   # a shipped name: its built package
        if arguments.command == "check":
            _check(arguments)
            return 0
        if arguments.output is None:
            arguments.output = default_output(arguments.package)
        result = run_ssp(arguments.package, engine=arguments.engine, master=arguments.master,
                         step=arguments.step, stop=arguments.stop, parameter_set=arguments.parameter_set,
                         output=arguments.output, variables=arguments.variables,
                         progress=not arguments.no_progress, variant=arguments.variant)
    except (SSPError, ShippedNameError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except SimulationInterrupted as interruption:
        print(f"interrupted: {interruption}", file=sys.stderr)
        return 130
    except Exception as error:  # an FMU or engine failing mid-run
        # an FMU's refusal (crane_cosim.fmu_session.FmuRefused) is a RuntimeError, named so
        kind = "RuntimeError" if isinstance(error, RuntimeError) else type(error).__name__
        print(f"error: {kind}: {' '.join(str(error).split())}", file=sys.stderr)
        return 1
    print(f"wrote {len(result)} rows, t = {result['time'][0]:g} .. {result['time'][-1]:g} s, "
          f"to {arguments.output}")
    return 0
