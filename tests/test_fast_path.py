"""The shim's fast path (crane_fmi/fast_path.py, shim_src/fast_path.c): TruckCrane's steps
run in C give the same bits as the same steps through Python.

Each scenario runs in a child process through fmpy's FMU2Slave (tests/fast_path_driver.py)
twice, with TRUCK_CRANE_FAST_PATH=0 (every call through pythonfmu and the Python slave)
and with the fast path on; per step the statuses, every Real and Boolean output and
fmi2LastSuccessfulTime, and every message must be identical. The scenarios go through
what the C side must hand back to Python: a slew past the damping matrix's rebuild
angle, the hook two-blocking at the head, force-mode luffing into its end stop, FMU
states saved and restored, a non-finite input, a crane that tips and its refused step,
two instances in turn and a reset. The fast path must also have run most steps (else
the comparison would compare Python with itself).
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from cli_fixtures import crane_fmu  # noqa: F401  (session fixture: TruckCrane built once)
from crane_fmi import shim_build
from tools import need

DRIVER = Path(__file__).resolve().parent / "fast_path_driver.py"

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the fast path is in the linux64 shim")


@pytest.fixture(autouse=True)
def _shim_compiler():
    need(shim_build.compiler("linux64"), "no C compiler: the FMU has no linux64 shim, so no fast path")


def run(scenario, fmu, fast, cwd):
    env = dict(os.environ, TRUCK_CRANE_FAST_PATH="1" if fast else "0")
    res = subprocess.run([sys.executable, str(DRIVER), scenario, str(fmu)], capture_output=True, text=True,
                         env=env, cwd=cwd, timeout=300)
    assert res.returncode == 0, (scenario, fast, res.returncode, res.stderr[-3000:])
    return json.loads(res.stdout)


def comparable(doc):
    """The document without the fast path's own count and the extraction folders."""
    if isinstance(doc, dict):
        return {k: comparable(v) for k, v in doc.items() if k != "fast_steps"}
    if isinstance(doc, list):
        return [comparable(x) for x in doc]
    if isinstance(doc, str):
        return re.sub(r"/tmp\S*/resources", "<extraction>/resources", doc)
    return doc


def rows(doc):
    return doc["rows"] if "rows" in doc else doc["a"]["rows"] + doc["b"]["rows"]


# scenario, least share of its steps the fast path must have run, what must show in it
CASES = [
    ("drive", 0.7, "two-blocking"),              # the steps at the head go to Python
    ("luff_stop", 0.6, "luff angle at its"),
    ("tipping", 0.9, "tipped over"),
    ("instances_and_reset", 0.5, None),
    ("misuse", 0.7, "steps must follow each other"),
]


@pytest.mark.parametrize("scenario,share,shows", CASES, ids=[c[0] for c in CASES])
def test_steps_in_c_are_the_steps_in_python(crane_fmu, tmp_path, scenario, share, shows):
    slow = run(scenario, crane_fmu, False, tmp_path)
    fast = run(scenario, crane_fmu, True, tmp_path)
    assert slow["fast_steps"] == 0
    n = len(rows(slow))
    assert fast["fast_steps"] >= share * n, (fast["fast_steps"], n)
    assert comparable(fast) == comparable(slow)
    if shows:
        assert shows in json.dumps(slow["messages"] if "messages" in slow else slow)
    # the runs moved (a comparison of two frozen runs would prove nothing)
    reals = [r["reals"] for r in rows(slow) if r["reals"]]
    assert len(reals) > 50 and reals[0] != reals[-1]


def test_last_successful_time_follows_the_steps_run_in_c(crane_fmu, tmp_path):
    doc = run("drive", crane_fmu, True, tmp_path)
    ok = [r for r in doc["rows"] if r["status"] == 0]
    assert all(abs(r["last"] - (r["t"] + 0.01)) < 1e-12 for r in ok)
    failed = [r for r in doc["rows"] if r["status"] != 0]
    assert failed and failed[-1]["last"] == pytest.approx(failed[-1]["t"])   # pythonfmu's: the step's start
