"""Malformed SSP packages, the command line and interrupted runs."""

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from crane_cosim.ssp import SimulationInterrupted, SSPError, main_ssp, run_ssp
from crane_cosim.ssp.masters import FixedStepMaster

sys.path.insert(0, str(Path(__file__).parent / "ssp_fixtures"))
import ssp_packages  # noqa: E402

PYTHON = sys.executable


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return ssp_packages.fixture_fmus_once(tmp_path_factory.mktemp)


def _omit_plant_fmu(spec):
    spec["components"][0]["omit_fmu"] = True


def _connect(*connection):
    return lambda spec: spec["connections"].append(connection)


def _rename_first_connection(start_element=None, end_connector=None):
    def edit(spec):
        start, start_connector, end, connector, transformation = spec["connections"][0]
        spec["connections"][0] = (start_element or start, start_connector, end, end_connector or connector,
                                  transformation)
    return edit


def _plant_connector(index, replacement):
    def edit(spec):
        spec["components"][0]["connectors"][index] = replacement
    return edit


def _plant_parameter(index, replacement):
    def edit(spec):
        spec["parameter_files"]["plant.ssv"][1][index] = replacement
    return edit


MALFORMED = {
    "missing FMU": (_omit_plant_fmu, ["component 'Plant'", "SspPlant.fmu", "not found"]),
    "unknown component": (_rename_first_connection(start_element="Crane"), ["unknown component 'Crane'"]),
    "unknown connector": (_rename_first_connection(end_connector="height"), ["no connector 'height'"]),
    "input to input": (_connect("Plant", "force", "Controller", "target_shift", None),
                       ["Plant.force -> Controller.target_shift", "is an input"]),
    "unit mismatch": (_connect("Plant", "position", "Controller", "target_shift", None),
                      ["Plant.position -> Controller.target_shift", "unit mismatch 'm' -> 'mm'"]),
    "connector unit differs from FMU": (_plant_connector(1, ("position", "output", "Real", "mm")),
                                        ["connector 'position'", "'mm'", "'m'"]),
    "connector kind differs from FMU": (_plant_connector(1, ("position", "input", "Real", "m")),
                                        ["connector 'position'", "declared input but is output"]),
    "unknown parameter": (_plant_parameter(0, ("masss", "Real", 2.0, "kg")), ["unknown variable 'masss'"]),
    "parameter below min": (_plant_parameter(0, ("mass", "Real", -1.0, "kg")),
                            ["plant.ssv", "'mass'", "outside [0.01, 1000.0]"]),
    "parameter above max": (_plant_parameter(0, ("mass", "Real", 2e3, "kg")), ["'mass'", "outside"]),
    "parameter unit": (_plant_parameter(0, ("mass", "Real", 2.0, "g")), ["'mass'", "unit 'g'"]),
    "input driven twice": (_connect("Plant", "position", "Controller", "position", None),
                           ["Controller.position is already driven"]),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_package_raises_sspError_naming_the_element(fmus, tmp_path, case):
    edit, fragments = MALFORMED[case]
    spec = ssp_packages.default_spec()
    edit(spec)
    package = ssp_packages.write_package(spec, fmus, tmp_path / "bad.ssp")
    with pytest.raises(SSPError) as raised:
        run_ssp(package, progress=False)
    message = str(raised.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message


def test_settings_errors(fmus, tmp_path):
    package = ssp_packages.write_package(ssp_packages.default_spec(), fmus, tmp_path / "ok.ssp")
    with pytest.raises(SSPError, match="unknown parameter set 'wet'"):
        run_ssp(package, parameter_set="wet", progress=False)
    with pytest.raises(SSPError, match="whole number of steps"):
        run_ssp(package, step=0.03, progress=False)
    with pytest.raises(SSPError, match="Ecos engine has only a Jacobi master"):
        run_ssp(package, engine="ecos", master="gauss-seidel", progress=False)
    with pytest.raises(SSPError, match="'Plant.mass_g'"):
        run_ssp(package, variables=["Plant.mass_g"], progress=False)
    with pytest.raises(SSPError, match="not found"):
        run_ssp(tmp_path / "absent.ssp")


def test_command_line_prints_one_line_and_exits_2(fmus, tmp_path, capsys):
    spec = ssp_packages.default_spec()
    _connect("Plant", "force", "Controller", "target_shift", None)(spec)
    package = ssp_packages.write_package(spec, fmus, tmp_path / "bad.ssp")
    assert main_ssp(["run", str(package)]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and captured.err.startswith("error: connection Plant.force")

    completed = subprocess.run([PYTHON, "-m", "crane_cosim.ssp", "run", str(package)],
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 2
    assert completed.stderr.splitlines() == [captured.err.strip()]


def test_command_line_runs_both_engines(fmus, tmp_path):
    package = ssp_packages.write_package(ssp_packages.default_spec(), fmus, tmp_path / "ok.ssp")
    outputs = {}
    for engine in ("fmpy", "ecos"):
        outputs[engine] = tmp_path / f"{engine}.csv"
        assert main_ssp(["run", str(package), "--engine", engine, "--step", "0.02", "--stop", "1",
                         "--output", str(outputs[engine]), "--no-progress"]) == 0
    fmpy_rows = list(csv.reader(outputs["fmpy"].open()))
    ecos_rows = list(csv.reader(outputs["ecos"].open()))
    assert len(fmpy_rows) == len(ecos_rows) == 52
    assert fmpy_rows[0] == ecos_rows[0]
    assert main_ssp(["check", str(package)]) == 0


def _assert_complete_rows(path, minimum_rows):
    rows = list(csv.reader(Path(path).open()))
    header, data = rows[0], rows[1:]
    assert len(data) >= minimum_rows
    for row in data:
        assert len(row) == len(header)
        [float(field) for field in row]
    times = [float(row[0]) for row in data]
    assert times == sorted(times)
    return data


def test_keyboard_interrupt_leaves_complete_rows(fmus, tmp_path, monkeypatch):
    package = ssp_packages.write_package(ssp_packages.default_spec(), fmus, tmp_path / "ok.ssp")
    original_step = FixedStepMaster.step
    calls = []

    def step_then_interrupt(self, time, step_size):
        calls.append(time)
        if len(calls) == 50:
            raise KeyboardInterrupt
        return original_step(self, time, step_size)

    monkeypatch.setattr(FixedStepMaster, "step", step_then_interrupt)
    output = tmp_path / "interrupted.csv"
    with pytest.raises(SimulationInterrupted) as raised:
        run_ssp(package, output=output, progress=False)
    data = _assert_complete_rows(output, 50)
    assert len(data) == 50 and raised.value.rows == 50
    assert float(data[-1][0]) == pytest.approx(0.49)


def test_sigint_on_the_command_line_exits_nonzero_with_one_line(fmus, tmp_path):
    package = ssp_packages.write_package(ssp_packages.default_spec(), fmus, tmp_path / "ok.ssp")
    output = tmp_path / "long.csv"
    process = subprocess.Popen([PYTHON, "-m", "crane_cosim.ssp", "run", str(package), "--stop", "100000",
                                "--output", str(output), "--no-progress"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not output.exists() or output.stat().st_size < 20000):
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert len(stderr.splitlines()) == 1 and stderr.startswith("interrupted: ")
    _assert_complete_rows(output, 10)
