"""The three FMUs under hostile use, driven through fmpy's FMU2Slave in subprocesses.

Each suite of tests/hostile_driver.py runs many cases in one child process, so that
a crash of the host (segfault, abort, fmi2Fatal) fails the test and names the case.
What must hold everywhere: no fmi2Fatal, no crash; every refusal is fmi2Discard on
the next doStep with an error message in the host's log that names the cause.
"""
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DRIVER = Path(__file__).resolve().parent / "hostile_driver.py"
FMUS = ["TruckCrane", "LuffHydraulics", "CraneController"]
FMI_OK, FMI_DISCARD, FMI_FATAL = 0, 2, 4


@pytest.fixture(scope="session")
def hostile_fmus(tmp_path_factory):
    spec = importlib.util.spec_from_file_location("build_fmu_script", ROOT / "build_fmu.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    dest = tmp_path_factory.mktemp("hostile")
    assert script.main(["--dest", str(dest)]) == 0
    return {name: dest / f"{name}.fmu" for name in FMUS}


def drive(*args, cwd):
    """Run one suite in a child process; the records, after checking it ended cleanly."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "fmu_src"))
    proc = subprocess.run([sys.executable, str(DRIVER), *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=600)
    records = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    last = records[-1]["case"] if records else "(none)"
    assert proc.returncode == 0, f"host died (rc {proc.returncode}) after case {last}: {proc.stderr[-2000:]}"
    assert last == "done"
    return records[:-1]


def assert_no_fatal(records):
    fatal = [r["case"] for r in records if r.get("worst", 0) >= FMI_FATAL]
    assert not fatal, fatal


@pytest.mark.parametrize("name", FMUS)
def test_every_parameter_at_its_limits_and_beyond(hostile_fmus, name, tmp_path):
    records = drive("parameters", hostile_fmus[name], cwd=tmp_path)
    assert_no_fatal(records)
    parameters = {r["parameter"] for r in records}
    assert len(records) >= 2 * len(parameters) and len(parameters) > 10
    for r in records:
        if not r["inside"]:    # refused: the step is discarded, the log names the parameter
            assert r["worst"] == FMI_DISCARD and any(r["parameter"] in m for m in r["errors"]), r
        elif r["worst"] == FMI_OK:  # accepted: finite results
            assert r["finite"] and not r["errors"], r
        else:                  # a value inside its own range, refused with the reason
            assert r["worst"] == FMI_DISCARD and r["errors"], r
    print(f"{name}: {len(records)} parameter cases, "
          f"{sum(r['worst'] == FMI_OK for r in records)} accepted")


@pytest.mark.parametrize("name", FMUS)
def test_foreign_broken_and_crafted_states_are_refused_and_never_unpickled(hostile_fmus, name, tmp_path):
    other = hostile_fmus["LuffHydraulics" if name != "LuffHydraulics" else "CraneController"]
    marker = tmp_path / "unpickled"
    records = drive("states", hostile_fmus[name], other, marker, cwd=tmp_path)
    assert_no_fatal(records)
    bad = [r for r in records if not r["case"].startswith(("state:good", "state:other"))]
    assert len(bad) >= 17
    for r in bad:
        assert r["step_status"] == FMI_DISCARD, r
        assert any("FMU state refused" in m for m in r["errors"]), r
        assert not r["marker_exists"], r
    assert not marker.exists()
    good = [r for r in records if r["case"].startswith("state:good")]
    assert len(good) == 2 and all(r["same"] and r["worst"] == FMI_OK for r in good), good
    if name == "TruckCrane":   # a state taken with other parameters simulates with them
        (other_params,) = [r for r in records if r["case"].startswith("state:other")]
        assert other_params["same"] and other_params["read_back"] == other_params["value"], other_params


@pytest.mark.parametrize("name", FMUS)
def test_calls_out_of_order_or_of_the_wrong_kind_are_refused(hostile_fmus, name, tmp_path):
    records = drive("lifecycle", hostile_fmus[name], cwd=tmp_path)
    assert_no_fatal(records)
    by_case = {r["case"]: r for r in records}
    assert "lifecycle:free_after_all" in by_case
    refused = [r for c, r in by_case.items() if c.startswith("lifecycle:") and "after" in r
               and c != "lifecycle:get_state_only"]
    assert len(refused) >= 22
    for r in refused:
        assert r["worst"] == FMI_DISCARD and r["errors"], r      # refused, with the cause
        assert r["after"] == [FMI_OK, FMI_OK], r                 # still answers get and terminate
    assert by_case["lifecycle:get_state_only"]["worst"] == FMI_OK
    assert by_case["lifecycle:step_before_init"]["worst"] == FMI_DISCARD
    assert by_case["lifecycle:fixed_value_kept"]["kept"]
    assert by_case["lifecycle:recover_by_state"]["worst"] == FMI_OK
    assert by_case["lifecycle:recover_by_reset"]["worst"] == FMI_OK


@pytest.mark.parametrize("name, package", [("TruckCrane", "truck_crane"), ("LuffHydraulics", "crane_parts")])
def test_an_fmu_without_its_bundled_physics_refuses_the_hosts_copy(hostile_fmus, name, package, tmp_path):
    # the host can import the project's packages (PYTHONPATH): the FMU must not use them
    (record,) = drive("unbundled", hostile_fmus[name], package, cwd=tmp_path)
    assert record["worst"] == FMI_DISCARD, record
    assert any(f"{package}" in m and "not bundled in this FMU" in m for m in record["errors"]), record


@pytest.mark.parametrize("name, package, physics", [("TruckCrane", "truck_crane", "truck_crane.simulator"),
                                                     ("LuffHydraulics", "crane_parts", "crane_parts.luff_hydraulics"),
                                                     ("CraneController", "crane_parts", "crane_parts.crane_controller")])
def test_a_second_extraction_of_one_build_reuses_its_bundled_modules(hostile_fmus, name, package, physics, tmp_path):
    # a host calling simulate_fmu in a loop: pythonfmu keeps every slave class alive, so
    # each extraction importing its own copy of the packages grew the host ~250-550 kB
    physics_file = physics.replace(".", "/") + ".py"
    first, again, missing, gone, other = drive("reextraction", hostile_fmus[name], package, physics_file,
                                               cwd=tmp_path)
    assert first["worst"] == FMI_OK, first
    # the first extraction's folder deleted: the next one runs on the modules already loaded
    assert again["worst"] == FMI_OK, again
    assert again["new"] == [], again["new"]
    assert physics in again["kept"] and "crane_fmi.slave_base" in again["kept"], again["kept"]
    if name == "TruckCrane":   # still the compiled kernel, though its sources are gone
        assert any("native kernel" in m for m in again["log"]), again["log"]
    # the same build with its physics removed, after complete extractions in this
    # process: pythonfmu takes the slave class it already imported without running the
    # slave module again; the guard checks this extraction's own files at initialization
    # (before: the first extraction's deleted copy ran, status OK)
    for rec, gone_file in ((missing, package + "/__init__.py"), (gone, physics_file)):
        assert rec["worst"] == FMI_DISCARD, rec
        assert any("not bundled in this FMU" in m and gone_file in m and "is missing" in m
                   for m in rec["errors"]), rec["errors"]
    # another build (digest) of the same FMU, its files all there: runs (pythonfmu takes
    # the slave class it imported first: the first build's code)
    assert other["worst"] == FMI_OK, other


def test_a_rigid_rope_paying_out_onto_a_landed_load_is_refused(hostile_fmus, tmp_path):
    (r,) = drive("rigid_rope", hostile_fmus["TruckCrane"], cwd=tmp_path)
    assert r["refused_at"] is not None and 0.5 < r["refused_at"] < 3.0, r   # lands after ~1.2 s
    assert r["worst"] == FMI_DISCARD and r["terminated"] and r["again"] == FMI_DISCARD, r
    first = r["errors"][0]
    assert "hoist.mode = 0 (rigid rope)" in first and "cannot push: the load is on the ground" in first
    assert "use hoist.mode 2" in first and len(first.splitlines()) == 1
