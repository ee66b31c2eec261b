"""Ecos and libcosim run in a child process; Ecos always applies the package's parameters.

Issue 23 item 14: an engine that crashes (Ecos segfaults on the Reference-FMUs'
Feedthrough.fmu) took the run with it: exit status 139, no message. Now the crash is one
error line naming the engine and the signal, exit status 1, and the rows delivered before
it are in the CSV. The crash is Probe.fmu's (tests/ssp_probe_fmu.c), on purpose: in
fmi2DoStep from t = 0.03 s, or in fmi2Instantiate. A foreign-shaped FMU (Integer, Boolean,
String, Enumeration variables) beside the crane runs in every engine, with the same
results in the child process as in this one.

Issue 23 item 12: Ecos applies no parameters when it is not told the set's name, silently;
`--engine ecos` and crane_fmi.ecos_command name it (a parameter that changes an output).

Crash runs go through the command line in a subprocess, so that a crash that is not
contained fails the test instead of ending pytest.
"""
import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from crane_cosim.ssp import engine_process, run_ssp
from ssp_probe_fmu import STEP, beside_the_crane, build_probe, probe_package
from standalone_truck_crane_lib import flavour_dirs  # noqa: F401  (session fixture)

ROOT = Path(__file__).resolve().parents[1]
EXTERNAL = ("ecos", "libcosim")
NAMES = {"ecos": "Ecos", "libcosim": "libcosim"}
pytestmark = pytest.mark.skipif(not engine_process.SUPPORTED, reason="the engines' child process is POSIX only")


@pytest.fixture(scope="module")
def probes(tmp_path_factory):
    folder = tmp_path_factory.mktemp("probe")
    return {"probe": build_probe(folder), "crash_on_load": build_probe(folder, crash_on_load=True),
            "folder": folder}


def _cli(tmp_path, package, engine, *options):
    output = tmp_path / "out" / f"{engine}.csv"
    proc = subprocess.run([sys.executable, "-m", "crane_cosim.ssp", "run", str(package), "--engine", engine,
                           "--no-progress", "-o", str(output), *options], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT / "fmu_src")})
    return proc, output


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("engine", EXTERNAL)
def test_an_engine_crashing_mid_run_is_one_error_line_and_the_rows_stay(engine, probes, tmp_path):
    package = probe_package(tmp_path / "crash.ssp", probes["probe"], {"crash_time": 0.03})
    proc, output = _cli(tmp_path, package, engine)
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-2000:])
    assert proc.stderr.strip().splitlines() == [
        f"error: RuntimeError: the {NAMES[engine]} engine crashed while stepping from t=0.03 s: "
        "its process was killed by SIGSEGV (signal 11)"]
    rows = _rows(output)
    assert [float(r["time"]) for r in rows] == pytest.approx([0.0, 0.01, 0.02, 0.03], abs=1e-12)
    assert [float(r["Probe.y"]) for r in rows] == pytest.approx([0.0, 0.01, 0.02, 0.03], abs=1e-12)
    assert sorted(p.name for p in output.parent.iterdir()) == [output.name]     # no partial file


@pytest.mark.parametrize("engine", EXTERNAL)
def test_an_engine_crashing_while_it_loads_is_one_error_line_and_no_file(engine, probes, tmp_path):
    package = probe_package(tmp_path / "crash_on_load.ssp", probes["crash_on_load"])
    proc, output = _cli(tmp_path, package, engine)
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-2000:])
    assert proc.stderr.strip().splitlines() == [
        f"error: RuntimeError: the {NAMES[engine]} engine crashed while loading the package: "
        "its process was killed by SIGSEGV (signal 11)"]
    assert not output.parent.exists() or not list(output.parent.iterdir())


@pytest.mark.parametrize("engine", EXTERNAL)
def test_ctrl_c_stops_the_run_between_steps_and_ends_the_child(engine, probes, tmp_path):
    import signal
    import time

    package = probe_package(tmp_path / "long.ssp", probes["probe"], stop=1000.0)     # 100,000 steps
    output = tmp_path / "long.csv"
    proc = subprocess.Popen([sys.executable, "-m", "crane_cosim.ssp", "run", str(package), "--engine", engine,
                             "--no-progress", "-o", str(output)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": str(ROOT / "fmu_src")})
    deadline = time.monotonic() + 60
    while (not output.exists() or len(output.read_text().splitlines()) < 50) and time.monotonic() < deadline:
        time.sleep(0.02)
    children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr[-2000:]
    rows = output.read_text().splitlines()[1:]
    assert f"; {len(rows)} complete rows in" in stderr and 50 <= len(rows) < 100_001
    assert [float(r.split(",")[0]) for r in rows] == pytest.approx([k * 0.01 for k in range(len(rows))])
    assert len(children) == 1 and not Path(f"/proc/{children[0]}").exists()    # the engine's child is gone


FOREIGN = {"fmpy": ["Probe.y", "Probe.u_seen", "Probe.steps", "Probe.mode", "Probe.odd", "Probe.label_out"],
           "ecos": ["Probe.y", "Probe.u_seen", "Probe.steps", "Probe.odd", "Probe.label_out"],  # no Enumeration
           "libcosim": ["Probe.y", "Probe.u_seen", "Probe.steps"]}          # its time series: Real, Integer


@pytest.fixture(scope="module")
def crane_and_probe(flavour_dirs, probes):  # noqa: F811
    return beside_the_crane(flavour_dirs["pythonfmu"] / "tyres.ssp", probes["probe"],
                            probes["folder"] / "tyres_probe.ssp")


def _foreign_run(package, engine):
    return run_ssp(package, engine=engine, stop=0.03, variables=FOREIGN[engine], progress=False)


@pytest.mark.parametrize("engine", ("fmpy",) + EXTERNAL)
def test_a_foreign_shaped_fmu_beside_the_crane_runs_in_every_engine(engine, crane_and_probe):
    result = _foreign_run(crane_and_probe, engine)
    np.testing.assert_allclose(result["time"], [0.0, 0.01, 0.02, 0.03], atol=1e-12)
    assert list(result["Probe.steps"]) == [0, 1, 2, 3]
    np.testing.assert_allclose(result["Probe.y"], result["time"], atol=1e-12)
    # the crane's luff angle reaches the probe through the connection, and back out
    assert np.all(result["Probe.u"] == result["Crane.q[12]"]) and result["Crane.q[12]"][0] == pytest.approx(1.3)
    if engine == "fmpy":
        assert list(result["Probe.mode"]) == [1, 2, 1, 2]
    if engine != "libcosim":
        assert list(result["Probe.odd"]) == [False, True, False, True]
        assert list(result["Probe.label_out"]) == ["probe"] * 4


@pytest.mark.parametrize("engine,kind", [("ecos", "an Enumeration"), ("libcosim", "Enumeration")])
def test_an_enumeration_an_engine_cannot_record_is_refused_before_the_run(engine, kind, probes, tmp_path):
    from crane_cosim.ssp import SSPError

    package = probe_package(tmp_path / "probe.ssp", probes["probe"])
    with pytest.raises(SSPError, match=f"'Probe.mode' is {kind}"):
        run_ssp(package, engine=engine, variables=["Probe.mode"], progress=False)


@pytest.mark.parametrize("engine", EXTERNAL)
def test_the_child_process_gives_the_rows_the_engine_gave_in_this_process(engine, crane_and_probe, monkeypatch):
    isolated = _foreign_run(crane_and_probe, engine)
    monkeypatch.setattr(engine_process, "SUPPORTED", False)      # the engine in this process, as before
    in_process = _foreign_run(crane_and_probe, engine)
    assert isolated.dtype == in_process.dtype
    for name in isolated.dtype.names:
        assert list(isolated[name]) == list(in_process[name]), name


# ---- item 12: Ecos and the parameter set's name

@pytest.mark.parametrize("set_name,chosen", [("probe", None), ("probe", "probe"), ("first_run", None)])
def test_engine_ecos_applies_the_package_parameters(set_name, chosen, probes, tmp_path):
    # y = gain * t: with the package's gain 3, not the FMU's own 1; as written
    # (init names the package's set) and from the copy Ecos gets for a chosen set
    package = probe_package(tmp_path / "gain.ssp", probes["probe"], {"gain": 3.0}, set_name=set_name)
    result = run_ssp(package, engine="ecos", parameter_set=chosen, progress=False, variables=["Probe.gain"])
    np.testing.assert_allclose(result["Probe.y"], 3.0 * result["time"], rtol=1e-12, atol=1e-15)
    assert result["Probe.y"][-1] == pytest.approx(0.3)


def test_ecos_not_applying_the_parameters_fails_the_run(probes, tmp_path):
    # what Ecos does when init names another set (or none): every FMU on its own start values
    from crane_cosim.ssp.ecos_engine import EcosEngine
    from crane_cosim.ssp.ssd_reader import open_package
    from crane_cosim.ssp.validation import plan_system

    package = probe_package(tmp_path / "gain.ssp", probes["probe"], {"gain": 3.0})
    engine = EcosEngine(plan_system(open_package(package)), ["Probe.y"], STEP)
    try:
        engine.as_written_set = "not_this_package's"
        with pytest.raises(RuntimeError, match=r"^Ecos did not apply the parameter Probe\.gain \(set \"not_this_"
                                               r"package's\"\): the FMU holds 1\.0, the package says 3\.0$"):
            engine.initialize(0.0, 0.1)
    finally:
        engine.close()


def test_the_ecos_command_names_the_package_parameter_set(probes, tmp_path):
    from crane_fmi.ecos_command import ecos_command

    package = probe_package(tmp_path / "gain.ssp", probes["probe"], {"gain": 3.0})
    argv, env = ecos_command(package, 0.1, STEP)
    assert argv[-2:] == ["--parameterSet", "probe"]
    assert ecos_command(package, 0.1, STEP, ["--parameterSet", "other"])[0][-2:] == ["--parameterSet", "other"]
    # the ecos program itself (10 steps: ecospy 0.7.2's program dies on fewer)
    proc = subprocess.run(argv, cwd=tmp_path, env={**os.environ, **env}, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = [[cell.strip() for cell in row] for row in csv.reader((tmp_path / "gain.csv").open())]
    header = rows[0]
    y = np.array([float(row[header.index("Probe::y[REAL]")]) for row in rows[1:]])
    t = np.array([float(row[header.index("time")]) for row in rows[1:]])
    assert len(t) >= 10 and y[-1] > 0
    np.testing.assert_allclose(y, 3.0 * t, rtol=1e-5, atol=1e-6)   # Ecos writes 6 decimals


def test_the_ecos_command_refuses_a_package_whose_bindings_name_several_sets(probes, tmp_path):
    import zipfile

    from crane_fmi.ecos_command import main
    from ssp_probe_fmu import SSD, parameter_set, probe_component, probe_ssd, write_archive
    from lxml import etree

    root = etree.fromstring(probe_ssd(binding="a.ssv"))
    probe_component(root.find(f".//{{{SSD}}}Elements"), binding="b.ssv", name="Second")
    package = write_archive(tmp_path / "two.ssp", {"SystemStructure.ssd": etree.tostring(root),
                                                   "a.ssv": parameter_set("a", {"gain": 2.0}),
                                                   "b.ssv": parameter_set("b", {"gain": 5.0})},
                            {"resources/Probe.fmu": probes["probe"]})
    assert "a.ssv" in zipfile.ZipFile(package).namelist()
    assert main([str(package)]) == 2
    assert main([str(package), "--", "--parameterSet", "a"]) == 0


def test_the_probe_fmu_under_address_and_undefined_behaviour_sanitizers(tmp_path):
    # every entry point with good and bad arguments, the deliberate crashes left out
    host = tmp_path / "probe_host"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-fsanitize=address,undefined",
                    "-fno-sanitize-recover=all", "-o", str(host), str(ROOT / "tests" / "ssp_probe_host.c"),
                    str(ROOT / "tests" / "ssp_probe_fmu.c")], check=True, capture_output=True, text=True)
    proc = subprocess.run([str(host)], capture_output=True, text=True, timeout=60)
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, "ok\n", "")


def test_what_the_child_sends_is_parsed_json_and_only_known_error_types_are_raised():
    # the channel carries JSON, never pickles: an error crosses as {type, message} and is
    # raised as itself only for the allowed types, else as a RuntimeError naming it
    import inspect
    import json

    from crane_cosim.ssp import SSPError
    from crane_cosim.ssp import engine_process as ep
    assert "pickle" not in inspect.getsource(ep).replace("never unpickled", "")
    for error in (SSPError("bad package"), RuntimeError("refused"), KeyError("x")):
        back = ep._error(json.loads(json.dumps(ep._error_message(error))))
        expected = type(error) if type(error).__name__ in ep.ERROR_TYPES else RuntimeError
        assert type(back) is expected, (error, back)
        assert str(error) in str(back)
    for junk in ({"type": "SystemExit", "message": "0"}, {"type": "SSPError"}, "text", None, [1, 2]):
        back = ep._error(junk)
        assert type(back) is RuntimeError, (junk, back)
