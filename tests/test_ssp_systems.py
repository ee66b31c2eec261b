"""The shipped SSP systems (ssp/, assembled by crane_cosim.ssp_packages): schema
validity, both engines agreeing, load holding, luff tracking, load-moment limiter.

The FMUs are built into a temporary folder with build_fmu.py's registry, the
archives assembled from ssp/ there (figures in docs/ssp.md).
"""
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

import fmpy
from crane_cosim import ssp_packages
from crane_cosim.ssp import open_package, plan_system, run_ssp

ROOT = Path(__file__).resolve().parents[1]
SCHEMAS = Path(fmpy.__file__).parent / "ssp" / "schema"
AGREEMENT = 1e-6          # relative, fmpy Jacobi vs Ecos
AGREEMENT_PROFILE = AGREEMENT   # luff_profile at 1 ms (at 2 ms it amplified round-off: docs/ssp.md)
HOLD_DRIFT = 5e-5         # rad over 10 s, valve closed (measured 1.8e-5, docs/ssp.md)
TRACKING_ERROR = 0.01     # rad, max |reference - angle| on the luff profile (docs/ssp.md)
LIMITER_THRESHOLD = 0.05  # limiter.threshold_fraction of the limiter sets (ssp/load_limiter, ssp/tyres)
LIMITER_STOP = 15.0       # s, the luff-down scenarios' stop time
SUPPORTS = [f"Crane.S{i}.{what}" for what in ("force", "lifted") for i in range(4)]


@pytest.fixture(scope="session")
def packages(tmp_path_factory):
    # in a subprocess: building imports the slave modules, whose bundled-package
    # cleanup would drop this process's truck_crane modules
    fmus = tmp_path_factory.mktemp("fmus")
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--dest", str(fmus)], check=True,
                   capture_output=True)
    dest = tmp_path_factory.mktemp("ssp")
    return {path.stem: path for path in ssp_packages.build_all(fmus, dest)}


def _run(packages, system, engine, parameter_set, stop, variables):
    return run_ssp(packages[system], engine=engine, parameter_set=parameter_set, stop=stop,
                   variables=variables, progress=False)


def test_sources_and_archives_validate_against_ssp10_schemas(packages):
    schemas = {ext: etree.XMLSchema(etree.parse(str(SCHEMAS / name))) for ext, name in
               ((".ssd", "SystemStructureDescription.xsd"), (".ssv", "SystemStructureParameterValues.xsd"),
                (".ssm", "SystemStructureParameterMapping.xsd"))}
    for path in packages.values():
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            assert "SystemStructure.ssd" in names and "AD16.ssv" in names
            assert any(n.startswith("resources/") and n.endswith(".fmu") for n in names)
            for name in names:
                ext = Path(name).suffix
                if ext in schemas:
                    schemas[ext].assertValid(etree.fromstring(archive.read(name)))
        plan_system(open_package(path))


def test_ad16_set_is_the_parameter_table():
    from truck_crane.parameters import PARAMETERS
    root = ssp_packages.ad16_parameter_set().getroot()
    values = {p.get("name"): float(p[0].get("value")) for p in root.iter(f"{{{ssp_packages.SSV}}}Parameter")}
    assert values == {n: float(p.value) for n, p in PARAMETERS.items()}


def test_hydraulics_initial_force_is_the_crane_static_force():
    values = ssp_packages.hydraulics_from_crane({"load.mass": 3000.0, "luff.mode": 1})
    # the static luff force of the 3 t case at 50 deg (kinematic-mode reaction), and the
    # stroke spans the crane's luff range
    assert values["cylinder.initial_force"] == pytest.approx(1.96e5, rel=0.01)
    assert 1.0 < values["cylinder.retracted_length"] < values["cylinder.retracted_length"] + values["cylinder.stroke"]


CASES = [("luff_hydraulics", "hold", 10.0, ["Crane.q[12]", "Hydraulics.cylinder.force"]),
         ("luff_hydraulics", "luff_profile", 10.0, ["Crane.q[12]", "Controller.luff.angle_reference"]),
         ("load_limiter", "limiter_on", LIMITER_STOP, ["Crane.q[12]", "Controller.limiter.active"] + SUPPORTS),
         ("load_limiter", "limiter_off", LIMITER_STOP, ["Crane.q[12]", "Controller.limiter.active"] + SUPPORTS),
         ("tyres", "tyres", LIMITER_STOP, ["Crane.q[12]", "Controller.limiter.active"] + SUPPORTS)]


@pytest.fixture(scope="session")
def results(packages):
    out = {}
    for system, parameter_set, stop, variables in CASES:
        for engine in ("fmpy", "ecos"):
            out[system, parameter_set, engine] = _run(packages, system, engine, parameter_set, stop, variables)
    return out


@pytest.mark.parametrize("system,parameter_set", [(c[0], c[1]) for c in CASES])
def test_engines_agree(results, system, parameter_set):
    a, b = results[system, parameter_set, "fmpy"], results[system, parameter_set, "ecos"]
    assert a.dtype.names == b.dtype.names and len(a) == len(b)
    for name in a.dtype.names:
        x, y = np.asarray(a[name], float), np.asarray(b[name], float)
        scale = max(np.abs(x).max(), 1e-12)
        tolerance = AGREEMENT_PROFILE if parameter_set == "luff_profile" else AGREEMENT
        assert np.abs(x - y).max() <= tolerance * scale, name


def test_hydraulics_hold_the_boom_with_the_valve_closed(results):
    r = results["luff_hydraulics", "hold", "fmpy"]
    angle = r["Crane.q[12]"]
    assert np.abs(angle - angle[0]).max() < HOLD_DRIFT


def test_luff_follows_the_profile(results):
    r = results["luff_hydraulics", "luff_profile", "fmpy"]
    error = r["Controller.luff.angle_reference"] - r["Crane.q[12]"]
    assert np.abs(error).max() < TRACKING_ERROR
    assert r["Crane.q[12]"][-1] - r["Crane.q[12]"][0] == pytest.approx(np.radians(5.0), abs=TRACKING_ERROR)


def _min_support_fraction(r):
    """min over time of min(S0..S3) / (sum S / 4), from the crane's support loads."""
    s = np.array([r[f"Crane.S{i}.force"] for i in range(4)], float)
    return float((s.min(axis=0) / (s.sum(axis=0) / 4.0)).min())


def _lifted(r):
    return bool(np.any([np.asarray(r[f"Crane.S{i}.lifted"], float) > 0.5 for i in range(4)]))


@pytest.mark.parametrize("system,parameter_set", [("load_limiter", "limiter_on"), ("tyres", "tyres")])
def test_limiter_on_keeps_the_supports_down(results, system, parameter_set):
    # measured (docs/ssp.md): outriggers min fraction 0.089, boom stopped at 1.217 rad;
    # tyres 0.109, stopped at 1.219 rad
    r = results[system, parameter_set, "fmpy"]
    assert np.asarray(r["Controller.limiter.active"], float).max() > 0.5, "the limiter never tripped"
    assert _min_support_fraction(r) > LIMITER_THRESHOLD
    assert not _lifted(r)
    assert r["Crane.q[12]"][-1] > 1.2   # stopped well above the profile's 1.08 rad


def test_limiter_off_lets_a_support_lift_off(results):
    # measured: the front supports lift off around t = 12.8-13.7 s, the crane settles back
    r = results["load_limiter", "limiter_off", "fmpy"]
    assert _lifted(r)
    assert _min_support_fraction(r) == pytest.approx(0.0, abs=1e-9)
    assert r["Crane.q[12]"][-1] == pytest.approx(1.08, abs=1e-3)
