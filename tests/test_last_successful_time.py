"""fmi2LastSuccessfulTime and fmi2Terminated of the pythonfmu FMUs (issue 23 items 8, 9).

pythonfmu 0.7.0's wrapper answers both from its own bookkeeping: NaN before the first
step, the host's requested time after a refused step (5.0 while the instance stayed at
0.03), and after fmi2Reset or fmi2SetFMUstate what it was before; the shim's fast path
answered NaN after fmi2Reset where Python answered 0.05. The shim now answers them from
the slave's own time and failed state (crane_fmi.fast_path.SlaveStatus), as the
standalone FMUs do (fmu_layer.c: the instance's time, and its failed state).

Each FMU runs tests/status_driver.py's call sequences (steps, a refused step, resets,
FMU states set, serialized and set after a reset) in a child process, every call
followed by both inquiries; TruckCrane with the fast path on and off.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from standalone_truck_crane_lib import flavour_dirs  # noqa: F401  (session fixture)

DRIVER = Path(__file__).resolve().parent / "status_driver.py"
FMUS = ("TruckCrane", "LuffHydraulics", "CraneController")


def run(fmu: Path, cwd: Path, fast: bool = True) -> dict:
    env = dict(os.environ, TRUCK_CRANE_FAST_PATH="1" if fast else "0")
    res = subprocess.run([sys.executable, str(DRIVER), str(fmu)], capture_output=True, text=True, env=env,
                         cwd=cwd, timeout=300)
    assert res.returncode == 0, (fmu, fast, res.returncode, res.stderr[-3000:])
    docs = [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]
    assert docs and docs[-1] == {"case": "end"}, res.stderr[-3000:]
    return {d["case"]: d["calls"] for d in docs[:-1]}


def answers(calls):
    """Per call: (label, last time, its status, terminated, its status)."""
    return [(c[0], *c[2:]) for c in calls]


def row(calls, label):
    return next(c for c in calls if c[0] == label)


def test_the_fast_path_answers_what_python_answers_after_every_call(flavour_dirs, tmp_path):
    fmu = flavour_dirs["pythonfmu"] / "TruckCrane.fmu"
    fast, python = run(fmu, tmp_path, fast=True), run(fmu, tmp_path, fast=False)
    assert fast.keys() == python.keys()
    for case in fast:
        diff = [(a, b) for a, b in zip(fast[case], python[case]) if a != b]
        assert not diff, (case, diff[:5])
        assert len(fast[case]) == len(python[case])


@pytest.mark.parametrize("name", FMUS)
def test_the_instance_time_and_failed_state_as_the_standalone_fmu_answers(flavour_dirs, tmp_path, name):
    py = run(flavour_dirs["pythonfmu"] / f"{name}.fmu", tmp_path)
    sa = run(flavour_dirs["standalone"] / f"{name}.fmu", tmp_path)
    refused = row(py["refused_step"], "step(5) refused")
    # the instance stays where its last step ended (3 steps of 0.01) and is failed
    assert refused[1] == 2 and refused[2] == pytest.approx(0.03, abs=1e-12) and refused[3:] == [0, 1, 0]
    # a reset instance is at t = 0 and not failed, and a start time is its time
    assert row(py["refused_then_reset"], "reset")[2:] == [0.0, 0, 0, 0]
    assert row(py["reset"], "setup(1.5)")[2] == 1.5
    # a state restored puts the instance at the state's time, and out of its failed state
    assert row(py["set_state"], "set_state(0.03)")[2:] == [pytest.approx(0.03, abs=1e-12), 0, 0, 0]
    assert row(py["set_state"], "set_state after refusal")[2:] == [pytest.approx(0.03, abs=1e-12), 0, 0, 0]
    for case in py:
        assert answers(py[case]) == answers(sa[case]), [
            (a, b) for a, b in zip(answers(py[case]), answers(sa[case])) if a != b][:5]
