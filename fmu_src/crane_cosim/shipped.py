"""Where the shipped files are: scenarios, SSP sources and the default build folder.

In a source checkout (editable install) they are the repository's ``scenarios/``,
``ssp/`` and ``dist/``.  An installed package (``pip install .``) carries copies of
``scenarios/`` and ``ssp/`` under ``crane_cosim/shipped/`` (setup.py puts them there)
and builds into ``./dist`` of the current folder.  The environment variable
``TRUCK_CRANE_DIST`` names another build folder for both.

:func:`resolve_package` turns ``ssp run NAME`` into the built package, as ``run NAME``
takes a shipped scenario.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["CHECKOUT", "in_checkout", "scenario_dir", "ssp_source_dir", "default_dist", "shipped_systems",
           "ShippedNameError", "resolve_package"]

#: the command that builds the shipped FMUs and packages, as errors name it
BUILD_COMMAND = "truck-crane build"

CHECKOUT = Path(__file__).resolve().parents[2]
PACKAGED = Path(__file__).resolve().parent / "shipped"


def in_checkout() -> bool:
    """True when running from the source tree (``pyproject.toml`` next to ``fmu_src/``)."""
    return (CHECKOUT / "pyproject.toml").is_file() and (CHECKOUT / "fmu_src").is_dir()


def _shipped(name: str) -> Path:
    return CHECKOUT / name if in_checkout() else PACKAGED / name


def scenario_dir() -> Path:
    """Folder of the shipped scenario TOML files."""
    return _shipped("scenarios")


def ssp_source_dir() -> Path:
    """Folder of the SSP system sources (``<system>/SystemStructure.ssd`` ...)."""
    return _shipped("ssp")


def default_dist() -> Path:
    """Where FMUs and SSP packages are built: ``$TRUCK_CRANE_DIST``, else the checkout's
    ``dist/``, else ``./dist``."""
    if os.environ.get("TRUCK_CRANE_DIST"):
        return Path(os.environ["TRUCK_CRANE_DIST"])
    return CHECKOUT / "dist" if in_checkout() else Path.cwd() / "dist"


def shipped_systems() -> list[str]:
    """Names of the shipped SSP systems (folders of :func:`ssp_source_dir` with a
    ``SystemStructure.ssd``)."""
    root = ssp_source_dir()
    return sorted(p.name for p in root.iterdir() if (p / "SystemStructure.ssd").is_file()) if root.is_dir() else []


class ShippedNameError(ValueError):
    """A package name or path that names nothing there is: one line, exit status 2."""


def _is_package(path: Path) -> bool:
    return path.is_file() or (path.is_dir() and (path / "SystemStructure.ssd").is_file())


def resolve_package(text: str) -> str:
    """The package ``ssp run``/``ssp check`` opens for ``text``.

    An existing ``.ssp`` file or package folder is itself. A bare name of a shipped
    system (``luff_hydraulics``) is its built package in :func:`default_dist`, also
    where the working directory holds a folder of that name that is no package (a
    note line says which is used). Anything missing: :class:`ShippedNameError`, naming
    ``truck-crane build`` where that is what makes it."""
    path = Path(text)
    systems = shipped_systems()
    bare = path.suffix == "" and len(path.parts) == 1
    built = default_dist() / f"{text}.ssp"
    if _is_package(path):
        if bare and text in systems and built.is_file():
            print(f"note: {text}: the package folder ./{text}, not the shipped {built} (give its path to run that)",
                  file=sys.stderr)
        return text
    if bare and text in systems:
        if not built.is_file():
            raise ShippedNameError(f"{text}: the shipped package is not built yet ({built} missing): run "
                                   f"`{BUILD_COMMAND}` (or `{BUILD_COMMAND} --only {text}`)")
        if path.exists():
            print(f"note: {text}: the shipped package {built} (./{text} is not a package)", file=sys.stderr)
        return str(built)
    if bare:
        raise ShippedNameError(f"{text}: no such package file or folder, and no shipped package of that name "
                               f"(shipped: {', '.join(systems)})")
    if not path.exists():
        hint = (f"run `{BUILD_COMMAND}` to build it" if path.suffix == ".ssp" and path.stem in systems
                else f"`{BUILD_COMMAND}` builds the shipped ones ({', '.join(systems)}) into {default_dist()}")
        raise ShippedNameError(f"package {text!r} not found; {hint}")
    return text       # a folder without SystemStructure.ssd, a non-zip file: the reader says why
