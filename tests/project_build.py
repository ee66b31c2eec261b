"""The project's FMUs and SSP packages, built once per test session.

``build_fmu.py --dest <session base>/project_build`` in a subprocess (building imports
the slave modules, whose bundle cleanup would drop this process's truck_crane modules):
the three pythonfmu FMUs and the SSP packages in the folder, the standalone flavour in
its ``standalone/``, exactly what `truck-crane build` writes to ``dist/``. A marker file
says the build is complete, so every fixture and module that asks (pytest runs a
session fixture imported into several modules once per module) gets the same build;
a lock file makes the processes of one session (pytest-xdist's workers) share it too.
Tests treat these files as read-only: one that changes an FMU works on a copy.
"""
from __future__ import annotations

import fcntl
import os
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FMU_NAMES = ("TruckCrane", "LuffHydraulics", "CraneController")


def session_base(base: Path) -> Path:
    """The folder a whole test session shares: ``base`` itself, or under pytest-xdist
    (each worker has its own ``base``, .../popen-gwN) the session's folder above them."""
    base = Path(base)
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@contextmanager
def once(folder: Path, name: str):
    """Hold ``folder``/``name``.lock: one process of the session at a time does what is
    inside (the first builds, the others then find its marker file)."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def build_project(base: Path) -> Path:
    """The folder of the session's build under ``base`` (built on the first call)."""
    shared = session_base(base)
    done = shared / "project_build"
    with once(shared, "project_build"):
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
