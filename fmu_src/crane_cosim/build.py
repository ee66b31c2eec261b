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

Without the win64 cross-compiler (mingw-w64) every FMU still builds; what the FMUs
then carry for win64 is one line (:func:`win64_summary`, read from the archives), and
each build step's own warning about it is shown with ``-v`` only.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import sys
import zipfile
from pathlib import Path

import crane_fmi
import crane_parts
import truck_crane
from crane_fmi.builder import build_fmu
from crane_fmi.pythonfmu_compat import UnsupportedPythonfmu

from . import ssp_packages
from .fmu_run import project_modules_kept
from .shipped import default_dist, ssp_source_dir

__all__ = ["FMUS", "SYSTEMS", "NAMES", "STANDALONE", "BuildError", "Win64Notes", "select", "build",
           "build_standalone", "win64_summary", "main", "add_arguments"]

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


class Win64Notes:
    """The build's warnings about win64 (no mingw-w64, or its compile failed): printed
    as they come with ``verbose``, else only kept for :func:`win64_summary`'s one line.
    Other warnings always go to stderr at once."""

    def __init__(self, verbose=False):
        self.verbose, self.lines = verbose, []
        self._stderr = None          # the real stderr while from_stderr() filters it

    def warn(self, text: str) -> None:
        text = text if text.startswith("warning:") else f"warning: {text}"
        if "win64" in text:
            self.lines.append(text)
        if self.verbose or "win64" not in text:
            print(text, file=self._stderr or sys.stderr)

    @contextlib.contextmanager
    def from_stderr(self):
        """Route the win64 warnings that a step prints on ``sys.stderr`` through
        :meth:`warn` (crane_fmi.builder.build_fmu passes no ``warn`` to its shim
        build, which prints them); everything else passes unchanged."""
        real = self._stderr = sys.stderr
        sys.stderr = _WarningFilter(real, self.warn)
        try:
            yield
        finally:
            sys.stderr, self._stderr = real, None


class _WarningFilter(io.TextIOBase):
    """A stderr stand-in: a write that is a ``warning: ...win64...`` message (print
    writes the message, then its newline) goes to ``warn``; the rest to ``stream``."""

    def __init__(self, stream, warn):
        super().__init__()
        self._stream, self._warn, self._taken = stream, warn, False

    def write(self, text):
        if text.startswith("warning:") and "win64" in text:
            self._warn(text.rstrip("\n"))
            self._taken = not text.endswith("\n")
            return len(text)
        if self._taken and text == "\n":        # the taken message's own end of line
            self._taken = False
            return len(text)
        self._taken = False
        return self._stream.write(text)

    def flush(self):
        self._stream.flush()


def _build_native(log, verbose, notes):
    from truck_crane.native import build_native
    try:
        path = build_native()
        if verbose:
            log(f"native crane kernel: {path}")
    except OSError as exc:          # no compiler: the FMU falls back to the Python kernels
        notes.warn(f"warning: native crane kernel not built ({exc}); the FMU uses the Python kernels")
    # the win64 DLL beside it, cross-compiled with mingw-w64, for Windows hosts
    from truck_crane.native_build import build_native_win64
    try:
        path = build_native_win64()
        if verbose:
            log(f"native crane kernel for win64: {path}")
    except OSError as exc:
        notes.warn(f"warning: win64 crane kernel not built ({exc}); TruckCrane.fmu carries the win64 "
                   "kernel of an earlier build of these sources if there is one, else on Windows it "
                   "uses the Python kernels")


def _win64_contents(path: Path) -> dict:
    """What one built FMU carries for win64, read from its archive: ``binary`` (any
    win64 library), ``guarded`` (the shim in front of pythonfmu's library, whose own
    name it then carries beside it), ``kernel`` (TruckCrane's native kernel DLL for
    the sources it bundles; None for FMUs without a kernel)."""
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        hash_file = "resources/truck_crane/_native/source_hash.txt"
        source_hash = zf.read(hash_file).decode().strip() if hash_file in names else None
    binaries = [n for n in names if n.startswith("binaries/win64/") and n.endswith(".dll")]
    kernel = None
    if source_hash is not None:
        kernel = f"resources/truck_crane/_native/libcrane_eom-win_amd64-{source_hash}.dll" in names
    return {"binary": bool(binaries), "guarded": "binaries/win64/pythonfmu-export.dll" in names,
            "kernel": kernel}


def _listed(names, singular, plural) -> str:
    return f"{', '.join(names)} {singular if len(names) == 1 else plural}"


def win64_summary(built, mingw_found: bool) -> str | None:
    """One line saying what the built FMUs carry for win64 where it is less than a full
    build gives (the shim, TruckCrane's native kernel, the standalone binaries); None
    when nothing is missing. ``built``: the paths :func:`build` returned."""
    unguarded, no_binary, python_kernels = [], [], []
    for path in (Path(p) for p in built):
        if path.suffix != ".fmu":
            continue
        label = f"{STANDALONE}/{path.name}" if path.parent.name == STANDALONE else path.name
        got = _win64_contents(path)
        if not got["binary"]:
            no_binary.append(label)
        elif path.parent.name != STANDALONE and not got["guarded"]:
            unguarded.append(label)
        if got["kernel"] is False:
            python_kernels.append(label)
    if not (unguarded or no_binary or python_kernels):
        return None
    parts = []
    if unguarded:
        parts.append(f"{_listed(unguarded, 'carries', 'carry')} pythonfmu's own win64 library, without "
                     "the project's shim (no GUID check or argument guards)")
    if python_kernels:
        parts.append(f"{_listed(python_kernels, 'runs', 'run')} the Python kernels on Windows "
                     "(no native win64 kernel)")
    if no_binary:
        parts.append(f"{_listed(no_binary, 'carries', 'carry')} no win64 binary")
    why = "no x86_64-w64-mingw32-gcc" if not mingw_found else "the win64 compile failed"
    return f"win64 ({why}): " + "; ".join(parts) + " (details: -v)"


def build(dest=None, only=None, verbose=False, log=print, notes=None) -> list[Path]:
    """Build the selected FMUs and SSP packages into ``dest``; returns their paths.

    One line per file built (``log``); ``verbose`` adds each FMU's contents. The win64
    warnings go to ``notes`` (a :class:`Win64Notes`; default: one of ``verbose``), and
    where there were any, one line on stderr says what the FMUs carry for win64.
    """
    notes = notes or Win64Notes(verbose)
    fmus, systems = select(only)
    dest = Path(dest) if dest else default_dist()
    dest.mkdir(parents=True, exist_ok=True)
    needed = list(fmus)
    if systems:     # the packages carry all three FMUs
        needed += [n for n in FMUS if n not in needed and not (dest / f"{n}.fmu").is_file()]
    built = []
    if "TruckCrane" in needed:
        _build_native(log, verbose, notes)
    for name in [n for n in FMUS if n in needed]:
        script, packages = FMUS[name]
        with project_modules_kept(), notes.from_stderr():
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
    built += build_standalone(dest / STANDALONE, fmus, systems, verbose, log, notes)
    if notes.lines:            # every caller (build, demo, run --engine fmu) gets the one line
        from truck_crane.native_build import mingw_compiler
        line = win64_summary(built, mingw_compiler() is not None)
        print(line or f"win64: {len(notes.lines)} warnings (see -v)", file=sys.stderr)
    return built


#: Folder of ``dest`` for the standalone (C, no Python) flavour of the FMUs and the SSP
#: packages built from them (crane_standalone).
STANDALONE = "standalone"


def build_standalone(dest, fmus, systems, verbose=False, log=print, notes=None) -> list[Path]:
    """The standalone flavour of the selected FMUs (those crane_standalone.specs lists)
    and of the selected SSP packages whose every FMU has one, into ``dest``; a package
    waits until all its FMUs have a standalone flavour (an entry in STANDALONE_FMUS)."""
    from crane_standalone.builder import build_standalone as build_one
    from crane_standalone.specs import STANDALONE_FMUS, systems_available

    dest = Path(dest)
    notes = notes or Win64Notes(verbose)
    packages = systems_available({s: ssp_packages.system_fmus(s, ssp_source_dir()) for s in systems})
    needed = [n for n in fmus if n in STANDALONE_FMUS]
    for system in packages:     # the FMUs a package carries, where not built yet
        needed += [n for n in ssp_packages.system_fmus(system, ssp_source_dir())
                   if n not in needed and not (dest / f"{n}.fmu").is_file()]
    built = []
    for name in [n for n in STANDALONE_FMUS if n in needed]:
        path = build_one(STANDALONE_FMUS[name], dest, quiet=not verbose, warn=notes.warn)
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
    except UnsupportedPythonfmu as exc:      # an environment to fix, not a usage error
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0
