"""Command line for running a project FMU (or SSP) in the Ecos CLI.

The ``ecos`` executable that ships with ``ecospy`` is a plain C++ program: it
has no Python interpreter, but a pythonfmu FMU needs one in the process.
Preloading ``libpython`` provides it, and ``PYTHONPATH`` points the embedded
interpreter at this environment's site-packages (numpy, scipy).  This module
finds both with :mod:`sysconfig` and prints or runs the command::

    python -m crane_fmi.ecos_command dist/TruckCrane.fmu --stop-time 5 --step-size 0.01
    python -m crane_fmi.ecos_command dist/TruckCrane.fmu --exec      # run it

The executable in the wheel lacks the execute bit; :func:`ecos_executable`
uses it in place when it is executable and otherwise a copy in a temporary
directory.
"""
from __future__ import annotations

import argparse
import os
import shlex
import shutil
import site
import stat
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from typing import Dict, List, Optional, Tuple


def libpython_path() -> Path:
    """Shared ``libpython`` of the running interpreter.

    Raises
    ------
    FileNotFoundError
        If the interpreter was built without a shared library (``--enable-shared``).
    """
    names = [sysconfig.get_config_var(k) for k in ("INSTSONAME", "LDLIBRARY")]
    dirs = [sysconfig.get_config_var(k) for k in ("LIBDIR", "LIBPL")] + [sys.base_prefix + "/lib"]
    for name in filter(None, names):
        for d in filter(None, dirs):
            candidate = Path(d) / name
            if candidate.is_file() and candidate.suffix != ".a":
                return candidate
    raise FileNotFoundError(f"no shared libpython found (looked for {names} in {dirs}); "
                            "the interpreter must be built with --enable-shared")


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
    env : dict of str to str
        Only the variables to add: ``LD_PRELOAD`` (libpython) and ``PYTHONPATH``
        (this environment's site-packages, then any existing ``PYTHONPATH``).
    """
    argv = [str(ecos_executable()), "simulate", "--path", str(Path(path).resolve()),
            "--stopTime", repr(float(stop_time)), "--stepSize", repr(float(step_size)), *(extra or [])]
    paths = [p for p in site.getsitepackages() if os.path.isdir(p)]
    if os.environ.get("PYTHONPATH"):
        paths.append(os.environ["PYTHONPATH"])
    env = {"PYTHONPATH": os.pathsep.join(paths)}
    if os.name != "nt":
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
    command, env = ecos_command(args.path, args.stop_time, args.step_size, extra)
    if args.exec:
        return subprocess.call(command, env={**os.environ, **env})
    print(" ".join(f"{k}={shlex.quote(v)}" for k, v in env.items()), shlex.join(command))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
