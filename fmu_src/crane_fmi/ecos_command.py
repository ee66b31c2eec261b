"""Command line for running a project FMU (or SSP) in the Ecos CLI.

The ``ecos`` executable that ships with ``ecospy`` is a plain C++ program: it
has no Python interpreter, but a pythonfmu FMU embeds one. The project's FMUs
load ``libpython`` themselves (their C shim, :mod:`crane_fmi.shim_build`);
``PYTHONPATH`` points the embedded interpreter at this environment's
site-packages (numpy, scipy), needed where they are not the interpreter's own
(a virtual environment). Only an FMU built without the shim (no C compiler at
build time) also needs ``libpython`` preloaded: :func:`ecos_command` adds
``LD_PRELOAD`` for those. This module prints or runs the command::

    python -m crane_fmi.ecos_command dist/TruckCrane.fmu --stop-time 5 --step-size 0.01
    python -m crane_fmi.ecos_command dist/TruckCrane.fmu --exec      # run it

The executable in the wheel lacks the execute bit; :func:`ecos_executable`
uses it in place when it is executable and otherwise a copy in a temporary
directory.

Ecos applies a package's parameters only by the name of their set (``--parameterSet
NAME``; ``EcosSimulation.init(t0, NAME)``) and without one applies none, without a
word: the FMUs then run on their own start values. So for an .ssp (or a package
folder) the command names the set when the caller did not (:func:`package_parameter_set`:
the one set the package's bindings name); a package whose bindings name several sets
is refused, since Ecos applies one of them only (``truck-crane ssp run --engine ecos``
applies all).
"""
from __future__ import annotations

import argparse
import io
import os
import shlex
import shutil
import site
import stat
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from .shim_build import INNER, libpython_path       # libpython_path: public here too


def needs_preload(path) -> bool:
    """True unless every FMU in ``path`` (an .fmu, or an .ssp carrying .fmu files) has
    the C shim in front of pythonfmu's Linux library (which then loads libpython
    itself); True also for anything that cannot be read as such."""
    def shimmed(archive: zipfile.ZipFile) -> bool:
        return f"binaries/linux64/{INNER['linux64'][1]}" in archive.namelist()
    try:
        with zipfile.ZipFile(path) as zf:
            if str(path).lower().endswith(".fmu"):
                return not shimmed(zf)
            inner = [n for n in zf.namelist() if n.lower().endswith(".fmu")]
            return not inner or not all(shimmed(zipfile.ZipFile(io.BytesIO(zf.read(n)))) for n in inner)
    except (OSError, zipfile.BadZipFile):
        return True


_SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
_SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"


def _outside(source: str, folder: Optional[Path]) -> Optional[str]:
    """Why ``source`` (an SSP source URI) is not a path inside the package, or None."""
    from pathlib import PurePosixPath
    from urllib.parse import unquote, urlsplit

    split = urlsplit(source)
    if split.scheme or split.netloc:
        return "a URI"
    for form in (source, unquote(source)):
        path = PurePosixPath(form.replace("\\", "/"))
        if path.is_absolute():
            return "an absolute path"
        depth = 0
        for part in path.parts:
            depth += -1 if part == ".." else 0 if part == "." else 1
            if depth < 0:
                return "it climbs out with '..'"
    if folder is not None:
        root = folder.resolve()
        target = (root / source).resolve()
        if target != root and root not in target.parents:
            return "a symbolic link out of it"
    return None


def check_sources(path) -> None:
    """Refuse a package (an .ssp or a folder) whose SystemStructure.ssd names a file
    outside it (an FMU, a parameter set, a mapping): Ecos would load it from there.

    Raises
    ------
    ValueError
        One line naming the source.
    """
    import xml.etree.ElementTree as ElementTree

    path = Path(path)
    data = (path / "SystemStructure.ssd").read_bytes() if path.is_dir() else \
        zipfile.ZipFile(path).read("SystemStructure.ssd")
    for node in ElementTree.fromstring(data).iter():
        source = node.get("source") if node.tag.startswith(_SSD) else None
        why = _outside(source, path if path.is_dir() else None) if source else None
        if why:
            raise ValueError(f"{path.name}: source {source!r} is not inside the package ({why}); "
                             "refused: Ecos would load it from outside")


def package_parameter_set(path) -> Optional[str]:
    """The name of the one parameter set the bindings of ``path``'s SystemStructure.ssd
    name (an .ssp archive or a package folder), or None when it binds none.

    Raises
    ------
    ValueError
        When the bindings name several sets (or a set has no name): Ecos would apply
        only the one named on its command line.
    """
    import xml.etree.ElementTree as ElementTree

    path = Path(path)
    if path.is_dir():
        def read(name):
            return (path / name).read_bytes()
    else:
        archive = zipfile.ZipFile(path)

        def read(name):
            return archive.read(name)
    root = ElementTree.fromstring(read("SystemStructure.ssd"))
    names = []
    for binding in root.iter(f"{_SSD}ParameterBinding"):
        if binding.get("source"):
            parameter_set = ElementTree.fromstring(read(binding.get("source")))
        else:
            parameter_set = binding.find(f"{_SSD}ParameterValues/{_SSV}ParameterSet")
        name = parameter_set.get("name") if parameter_set is not None else None
        if name not in names:
            names.append(name)
    if len(names) > 1 or None in names or "" in names:
        raise ValueError(f"{path.name}: its bindings name the parameter sets {names}; Ecos applies one set by "
                         "name (--parameterSet NAME) and none without it: name the set to apply after --, "
                         "or run the package with `truck-crane ssp run --engine ecos`, which applies all")
    return names[0] if names else None


def ecos_executable() -> Path:
    """Path of an executable ``ecos`` binary from ``ecospy``."""
    import ecospy
    binary = Path(ecospy.__file__).parent / "binaries" / ("ecos.exe" if os.name == "nt" else "ecos")
    if not binary.is_file():
        raise FileNotFoundError(f"{binary} is missing (is ecospy installed?)")
    if os.access(binary, os.X_OK):
        return binary
    copy = Path(tempfile.gettempdir()) / f"ecos-{os.getuid() if hasattr(os, 'getuid') else 0}" / binary.name
    if not copy.is_file() or copy.stat().st_size != binary.stat().st_size:
        copy.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(binary, copy)
    copy.chmod(copy.stat().st_mode | stat.S_IXUSR)
    return copy


def ecos_command(path, stop_time: float = 1.0, step_size: float = 0.01,
                 extra: Optional[List[str]] = None) -> Tuple[List[str], Dict[str, str]]:
    """The Ecos CLI call for ``path`` (an .fmu or .ssp) and the environment it needs.

    Returns
    -------
    argv : list of str
        For a package (.ssp or folder) ``--parameterSet NAME`` is added unless
        ``extra`` names one (:func:`package_parameter_set`; ValueError if it cannot);
        a package naming a file outside itself is refused (:func:`check_sources`).
    env : dict of str to str
        Only the variables to add: ``PYTHONPATH`` (this environment's site-packages,
        then any existing ``PYTHONPATH``) and, on Linux for FMUs without the shim
        (:func:`needs_preload`), ``LD_PRELOAD`` (libpython).
    """
    extra = list(extra or [])
    is_package = Path(path).is_dir() or str(path).lower().endswith(".ssp")
    if is_package:
        check_sources(path)
    if is_package and not any(a == "--parameterSet" or a.startswith("--parameterSet=") for a in extra):
        name = package_parameter_set(path)      # without it Ecos applies no parameter at all
        if name is not None:
            extra += ["--parameterSet", name]
    argv = [str(ecos_executable()), "simulate", "--path", str(Path(path).resolve()),
            "--stopTime", repr(float(stop_time)), "--stepSize", repr(float(step_size)), *extra]
    paths = [p for p in site.getsitepackages() if os.path.isdir(p)]
    if os.environ.get("PYTHONPATH"):
        paths.append(os.environ["PYTHONPATH"])
    env = {"PYTHONPATH": os.pathsep.join(paths)}
    if os.name != "nt" and needs_preload(path):
        preload = [str(libpython_path())] + ([os.environ["LD_PRELOAD"]] if os.environ.get("LD_PRELOAD") else [])
        env["LD_PRELOAD"] = " ".join(preload)
    return argv, env


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Print (or run) the Ecos CLI command for a pythonfmu FMU or SSP.")
    parser.add_argument("path", help=".fmu or .ssp to simulate")
    parser.add_argument("--stop-time", type=float, default=1.0)
    parser.add_argument("--step-size", type=float, default=0.01)
    parser.add_argument("--exec", action="store_true", help="run the command instead of printing it")
    args, extra = parser.parse_known_args(argv)  # unknown options go to ecos (e.g. --noCsv)
    extra = [a for a in extra if a != "--"]
    try:
        command, env = ecos_command(args.path, args.stop_time, args.step_size, extra)
    except (ValueError, OSError, KeyError) as error:     # KeyError: a file the archive lacks
        print(f"error: {' '.join(str(error).split())}", file=sys.stderr)
        return 2
    if args.exec:
        return subprocess.call(command, env={**os.environ, **env})
    print(" ".join(f"{k}={shlex.quote(v)}" for k, v in env.items()), shlex.join(command))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
