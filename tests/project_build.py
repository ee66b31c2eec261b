"""The project's FMUs and SSP packages, built once per test session.

``build_fmu.py --dest <session base>/project_build`` in a subprocess (building imports
the slave modules, whose bundle cleanup would drop this process's truck_crane modules):
the three pythonfmu FMUs and the SSP packages in the folder, the standalone flavour in
its ``standalone/``, exactly what `truck-crane build` writes to ``dist/``. A marker file
says the build is complete, so every fixture and module that asks (pytest runs a
session fixture imported into several modules once per module) gets the same build.
Tests treat these files as read-only: one that changes an FMU works on a copy.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FMU_NAMES = ("TruckCrane", "LuffHydraulics", "CraneController")


def build_project(base: Path) -> Path:
    """The folder of the session's build under ``base`` (built on the first call)."""
    done = Path(base) / "project_build"
    if not (done / "ok").is_file():
        proc = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--dest", str(done)],
                              capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
        (done / "ok").write_text("")
    return done


@pytest.fixture(scope="session")
def project_build(tmp_path_factory) -> Path:
    """Folder with TruckCrane.fmu, LuffHydraulics.fmu, CraneController.fmu (pythonfmu),
    the .ssp packages, and standalone/ with the standalone flavour of all of them."""
    return build_project(tmp_path_factory.getbasetemp())


def pythonfmu_fmus(folder: Path) -> dict:
    """{model name: pythonfmu FMU} of a build folder."""
    return {name: folder / f"{name}.fmu" for name in FMU_NAMES}


def ssp_packages(folder: Path) -> dict:
    """{system name: .ssp} of a build folder."""
    return {p.stem: p for p in sorted(folder.glob("*.ssp"))}
