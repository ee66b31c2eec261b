"""Two different pythonfmu FMUs first instantiated at the same moment on two threads of
one process (issue 23 item 5): a C host without Python (tests/threads_host.c, pthreads)
and an fmpy host's Python threads (tests/threads_driver.py), each run in fresh
processes, since only a process's first instantiations race.

Each FMU carries its own copy of the shim and of pythonfmu's library, so neither's
static mutex guards the other: both started the interpreter (a crash, or "Fatal Python
error: pyinit_core_reconfigure"), or their slave scripts' imports interleaved and one
dropped the other's modules (findClass KeyError('crane_fmi.slave_base'), a wrong "is not
bundled" refusal). Measured before the shim's process-wide lock (process_lock.c): the C
host failed 5 of 5 runs, the Python host 4 of 6; after: 8 of 8 and 6 of 6 ran. A host
that calls fmi2Instantiate holding the GIL (ctypes.PyDLL) must not wait for that lock
while another thread holds it and waits for the GIL (it deadlocked until the waiter let
the GIL go: 3 of 3 runs).
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from standalone_truck_crane_lib import flavour_dirs  # noqa: F401  (session fixture)
from test_shim_memory import c_host, extracted

TESTS = Path(__file__).resolve().parent
RUNS = 8
PAIR = ("TruckCrane", "LuffHydraulics")

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a linux64 C host")


def test_a_c_host_instantiates_two_fmus_on_two_threads_at_once(flavour_dirs, tmp_path):
    host = c_host(tmp_path, "threads_host.c")
    args = []
    for name in PAIR:
        args += map(str, extracted(flavour_dirs["pythonfmu"] / f"{name}.fmu", tmp_path / name))
    failed = []
    for run in range(RUNS):
        res = subprocess.run([str(host), "2", "3", *args], capture_output=True, text=True, timeout=120)
        if res.returncode != 0 or "threads=2 ok" not in res.stdout:
            failed.append((run, res.returncode, res.stderr[-1500:]))
    assert not failed, f"{len(failed)} of {RUNS} runs failed; first: {failed[0]}"


def test_python_threads_instantiate_two_fmus_at_once(flavour_dirs, tmp_path):
    fmus = [str(flavour_dirs["pythonfmu"] / f"{name}.fmu") for name in PAIR]
    failed = []
    for run in range(RUNS):
        res = subprocess.run([sys.executable, str(TESTS / "threads_driver.py"), "2", *fmus], capture_output=True,
                             text=True, cwd=tmp_path, timeout=120)
        lines = [json.loads(x) for x in res.stdout.splitlines() if x.startswith("{")]
        if res.returncode != 0 or not lines or lines[-1]["errors"] or lines[-1]["log"]:
            failed.append((run, res.returncode, lines[-1] if lines else res.stderr[-1500:]))
    assert not failed, f"{len(failed)} of {RUNS} runs failed; first: {failed[0]}"


def test_threads_that_hold_the_gil_while_they_instantiate_do_not_deadlock(flavour_dirs, tmp_path):
    fmus = [str(flavour_dirs["pythonfmu"] / f"{name}.fmu") for name in PAIR]
    failed = []
    for run in range(RUNS // 2):
        try:
            res = subprocess.run([sys.executable, str(TESTS / "threads_driver.py"), "gil", "3", *fmus],
                                 capture_output=True, text=True, cwd=tmp_path, timeout=60)
        except subprocess.TimeoutExpired:
            failed.append((run, "deadlocked: no answer in 60 s"))
            continue
        lines = [json.loads(x) for x in res.stdout.splitlines() if x.startswith("{")]
        if res.returncode != 0 or not lines or lines[-1]["errors"] or lines[-1]["log"]:
            failed.append((run, res.returncode, lines[-1] if lines else res.stderr[-1500:]))
    assert not failed, f"{len(failed)} of {RUNS // 2} runs failed; first: {failed[0]}"
