"""Where the shipped files are: scenarios, SSP sources and the default build folder.

In a source checkout (editable install) they are the repository's ``scenarios/``,
``ssp/`` and ``dist/``.  An installed package (``pip install .``) carries copies of
``scenarios/`` and ``ssp/`` under ``crane_cosim/shipped/`` (setup.py puts them there)
and builds into ``./dist`` of the current folder.  The environment variable
``TRUCK_CRANE_DIST`` names another build folder for both.
"""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["CHECKOUT", "in_checkout", "scenario_dir", "ssp_source_dir", "default_dist"]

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
