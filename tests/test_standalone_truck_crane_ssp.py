"""The SSP packages built from the standalone FMUs (truck-crane build writes them into
dist/standalone/ once every FMU of a package has a standalone flavour:
crane_standalone.specs.systems_available, crane_cosim.build.build_standalone) against
the pythonfmu packages: each package in the project runner (truck-crane ssp run) with
each of its engines, fmpy, Ecos and libcosim, the same columns, rows and values within
1e-9 of each column's scale."""
import io
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from crane_cosim.ssp_packages import SYSTEMS
from standalone_truck_crane_lib import FLAVOURS, TOLERANCE, flavour_dirs  # noqa: F401
from tools import need_module

ENGINES = ("fmpy", "ecos", "libcosim")
STOP = 3.0                       # s of each package's run (its default experiment: 10-15 s)
#: recorded besides each package's own outputs (Real: libcosim records Reals and Integers)
EXTRA = ["Crane.q[12]", "Crane.rope.force", "Crane.S0.force", "Crane.S3.force", "Crane.luff.cylinder_force_required",
         "Crane.energy.dissipated", "Crane.boom.tip.z"]


def test_the_standalone_packages_carry_the_standalone_fmus(flavour_dirs):
    for system in SYSTEMS:
        for flavour in FLAVOURS:
            with zipfile.ZipFile(flavour_dirs[flavour] / f"{system}.ssp") as ssp:
                fmus = [n for n in ssp.namelist() if n.endswith(".fmu")]
                assert "resources/TruckCrane.fmu" in fmus, (system, fmus)
                for name in fmus:
                    with zipfile.ZipFile(io.BytesIO(ssp.read(name))) as fmu:
                        md = fmu.read("modelDescription.xml")
                        needs_python = b'needsExecutionTool="true"' in md
                        assert needs_python == (flavour == "pythonfmu"), (system, flavour, name)
                        built = (flavour_dirs[flavour] / name.split("/")[-1]).read_bytes()
                        assert ssp.read(name) == built, (system, flavour, name)   # the FMUs built beside


def _run(package, engine, output):
    proc = subprocess.run([sys.executable, "-m", "crane_cosim", "ssp", "run", str(package), "--engine", engine,
                           "--stop", repr(STOP), "--no-progress", "-o", str(output),
                           *[a for v in EXTRA for a in ("--variable", v)]],
                          capture_output=True, text=True, timeout=600, cwd=output.parent)
    assert proc.returncode == 0, f"{package.parent.name}/{package.name} {engine}: {proc.stderr[-3000:]}"
    lines = output.read_text().splitlines()
    return lines[0].split(","), np.array([[float(x) for x in line.split(",")] for line in lines[1:]])


@pytest.fixture(scope="module")
def runs(flavour_dirs, tmp_path_factory):
    """{(system, engine, flavour): (header, rows)}, three runs at a time."""
    need_module("ecospy", "the Ecos engine of truck-crane ssp run")
    need_module("libcosimpy", "the libcosim engine of truck-crane ssp run")
    out_dir = tmp_path_factory.mktemp("standalone_ssp")
    jobs = {(s, e, f): (flavour_dirs[f] / f"{s}.ssp", e, out_dir / f"{s}_{e}_{f}.csv")
            for s in SYSTEMS for e in ENGINES for f in FLAVOURS}
    with ThreadPoolExecutor(3) as pool:
        futures = {k: pool.submit(_run, *v) for k, v in jobs.items()}
        return {k: f.result() for k, f in futures.items()}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("system", SYSTEMS)
def test_a_standalone_package_runs_as_the_pythonfmu_one(runs, system, engine):
    (py_header, py), (sa_header, sa) = runs[system, engine, "pythonfmu"], runs[system, engine, "standalone"]
    assert sa_header == py_header and len(py_header) >= 1 + len(EXTRA)
    assert sa.shape == py.shape and py.shape[0] == int(round(STOP / (py[1, 0] - py[0, 0]))) + 1
    assert np.array_equal(sa[:, 0], py[:, 0])
    scale = np.abs(py).max(axis=0)
    scale[scale == 0] = 1.0
    deviation = np.abs(sa - py) / scale
    worst = int(deviation.max(axis=0).argmax())
    print(f"\n{system} in {engine}: {py.shape[0]} rows x {py.shape[1] - 1} signals, worst deviation over scale "
          f"{deviation.max():.2g} ({py_header[worst]})")
    assert deviation.max() <= TOLERANCE, (py_header[worst], deviation.max())
    # the run moves: the crane's outputs change over it
    assert all(np.ptp(py[:, py_header.index(v)]) > 0 for v in EXTRA[:3])
