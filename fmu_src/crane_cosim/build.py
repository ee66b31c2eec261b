"""Build everything a user runs: the three FMUs and the SSP packages, into ``dist/``.

``dist/standalone/`` gets the standalone flavour (C, no Python inside) of the FMUs
that have one (:mod:`crane_standalone`), and the SSP packages built from them once
every FMU of a package has one.

``truck-crane build`` and ``python build_fmu.py`` both call :func:`main`.  Names
given to ``--only`` are FMU model names (``TruckCrane``, ``LuffHydraulics``,
``CraneController``) or SSP system names (``luff_hydraulics``, ``load_limiter``,
``tyres``); any other name is an error (exit status 2), so a typo never builds
nothing quietly.  An SSP package needs the FMUs it carries: those missing from the
destination are built first.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import crane_fmi
import crane_parts
import truck_crane
from crane_fmi.builder import build_fmu

from . import ssp_packages
from .fmu_run import project_modules_kept
from .shipped import default_dist, ssp_source_dir

__all__ = ["FMUS", "SYSTEMS", "NAMES", "STANDALONE", "BuildError", "select", "build", "build_standalone", "main",
           "add_arguments"]

_SLAVES = Path(crane_fmi.__file__).resolve().parent / "slaves"
_FMI = Path(crane_fmi.__file__).resolve().parent
_PARTS = Path(crane_parts.__file__).resolve().parent
_PHYSICS = Path(truck_crane.__file__).resolve().parent

#: FMU model name -> (slave script, packages bundled under resources/).
FMUS = {
    "TruckCrane": (_SLAVES / "truck_crane_slave.py", (_FMI, _PHYSICS)),
    "LuffHydraulics": (_SLAVES / "luff_hydraulics_slave.py", (_FMI, _PARTS)),
    "CraneController": (_SLAVES / "crane_controller_slave.py", (_FMI, _PARTS)),
}
SYSTEMS = tuple(ssp_packages.SYSTEMS)
NAMES = tuple(FMUS) + SYSTEMS


class BuildError(ValueError):
    """An unknown name to build: one line naming it and the known names."""


def select(only) -> tuple[list[str], list[str]]:
    """(FMU names, SSP system names) to build; everything when ``only`` is empty."""
    if not only:
        return list(FMUS), list(SYSTEMS)
    unknown = [n for n in only if n not in NAMES]
    if unknown:
        hints = []
        for n in unknown:
            same = [k for k in NAMES if k.lower() == n.lower()]
            hints.append(f"{n!r}" + (f" (did you mean {same[0]!r}?)" if same else ""))
        raise BuildError(f"unknown name(s) to build: {', '.join(hints)}; known: {', '.join(NAMES)}")
    return [n for n in FMUS if n in only], [n for n in SYSTEMS if n in only]


def _build_native(log, verbose):
    from truck_crane.native import build_native
    try:
        path = build_native()
        if verbose:
            log(f"native crane kernel: {path}")
    except OSError as exc:          # no compiler: the FMU falls back to the Python kernels
        print(f"warning: native crane kernel not built ({exc}); the FMU uses the Python kernels",
              file=sys.stderr)
    # the win64 DLL beside it, cross-compiled with mingw-w64, for Windows hosts
    from truck_crane.native_build import build_native_win64
    try:
        path = build_native_win64()
        if verbose:
            log(f"native crane kernel for win64: {path}")
    except OSError as exc:
        print(f"warning: win64 crane kernel not built ({exc}); on Windows the FMU uses the "
              "Python kernels", file=sys.stderr)


def build(dest=None, only=None, verbose=False, log=print) -> list[Path]:
    """Build the selected FMUs and SSP packages into ``dest``; returns their paths.

    One line per file built (``log``); ``verbose`` adds each FMU's contents.
    """
    fmus, systems = select(only)
    dest = Path(dest) if dest else default_dist()
    dest.mkdir(parents=True, exist_ok=True)
    needed = list(fmus)
    if systems:     # the packages carry all three FMUs
        needed += [n for n in FMUS if n not in needed and not (dest / f"{n}.fmu").is_file()]
    built = []
    if "TruckCrane" in needed:
        _build_native(log, verbose)
    for name in [n for n in FMUS if n in needed]:
        script, packages = FMUS[name]
        with project_modules_kept():
            path = build_fmu(script, dest, project_files=packages, quiet=not verbose)
        if path.stem != name:
            raise RuntimeError(f"{script} built {path.name}, expected {name}.fmu")
        if not verbose:
            log(f"built {path} ({path.stat().st_size / 1e3:.0f} kB)")
        built.append(path)
    for system in systems:
        path = ssp_packages.build_package(system, dest, dest, sources=ssp_source_dir())
        log(f"built {path} ({path.stat().st_size / 1e3:.0f} kB)")
        built.append(path)
    built += build_standalone(dest / STANDALONE, fmus, systems, verbose, log)
    return built


#: Folder of ``dest`` for the standalone (C, no Python) flavour of the FMUs and the SSP
#: packages built from them (crane_standalone).
STANDALONE = "standalone"


def build_standalone(dest, fmus, systems, verbose=False, log=print) -> list[Path]:
    """The standalone flavour of the selected FMUs (those crane_standalone.specs lists)
    and of the selected SSP packages whose every FMU has one, into ``dest``; a package
    waits until all its FMUs have a standalone flavour (an entry in STANDALONE_FMUS)."""
    from crane_standalone.builder import build_standalone as build_one
    from crane_standalone.specs import STANDALONE_FMUS, systems_available

    dest = Path(dest)
    packages = systems_available({s: ssp_packages.system_fmus(s, ssp_source_dir()) for s in systems})
    needed = [n for n in fmus if n in STANDALONE_FMUS]
    for system in packages:     # the FMUs a package carries, where not built yet
        needed += [n for n in ssp_packages.system_fmus(system, ssp_source_dir())
                   if n not in needed and not (dest / f"{n}.fmu").is_file()]
    built = []
    for name in [n for n in STANDALONE_FMUS if n in needed]:
        path = build_one(STANDALONE_FMUS[name], dest, quiet=not verbose)
        if not verbose:
            log(f"built {path} ({path.stat().st_size / 1e3:.0f} kB)")
        built.append(path)
    for system in packages:
        path = ssp_packages.build_package(system, dest, dest, sources=ssp_source_dir())
        log(f"built {path} ({path.stat().st_size / 1e3:.0f} kB)")
        built.append(path)
    if verbose:
        for system in [s for s in systems if s not in packages]:
            log(f"{STANDALONE}/{system}.ssp waits for standalone flavours of all its FMUs")
    return built


def add_arguments(p):
    p.add_argument("--dest", help="output folder (default: dist/ of the checkout, else ./dist)")
    p.add_argument("--only", nargs="+", metavar="NAME",
                   help=f"build only these (any of: {', '.join(NAMES)})")
    p.add_argument("-v", "--verbose", action="store_true", help="list each FMU's contents")


def main(argv=None) -> int:
    """``python build_fmu.py`` / ``truck-crane build``; returns the exit status."""
    parser = argparse.ArgumentParser(prog="build_fmu.py", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    return run(args)


def run(args) -> int:
    try:
        build(args.dest, args.only, args.verbose)
    except BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0
