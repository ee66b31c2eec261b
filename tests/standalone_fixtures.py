"""Both flavours of the helper FMUs, built once per test session (into the session's
base temporary folder, so that every test module that asks gets the same build)."""
import subprocess
import sys
from pathlib import Path

import pytest

from project_build import build_project

ROOT = Path(__file__).resolve().parent.parent
DRIVER = Path(__file__).resolve().parent / "standalone_driver.py"
HELPERS = ("LuffHydraulics", "CraneController")
SLAVES = {"LuffHydraulics": "luff_hydraulics_slave.py", "CraneController": "crane_controller_slave.py"}


def _build(base: Path) -> dict:
    done = build_project(base)      # the session's one build (tests/project_build.py)
    return {"pythonfmu": {n: done / f"{n}.fmu" for n in HELPERS},
            "standalone": {n: done / "standalone" / f"{n}.fmu" for n in HELPERS}}


@pytest.fixture(scope="session")
def flavours(tmp_path_factory):
    """{"pythonfmu" | "standalone": {model name: FMU path}}."""
    return _build(tmp_path_factory.getbasetemp())


def drive(*args, cwd, timeout=300):
    """Run the driver in a subprocess: its JSON records (a crash fails here)."""
    import json
    proc = subprocess.run([sys.executable, str(DRIVER), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)
    assert proc.returncode == 0, f"driver {args[0]} crashed (rc {proc.returncode}):\n{proc.stderr[-3000:]}"
    return records(proc.stdout)


def records(stdout: str) -> list:
    """The driver's records, checked to be complete (its last line is the "end" record)."""
    import json
    out = [json.loads(line) for line in stdout.splitlines()]
    assert out and out[-1] == {"case": "end"}, "the driver stopped before its last case"
    return out[:-1]


def effective_status(call) -> int:
    """The status a pythonfmu-flavour call stands for in the standalone flavour.

    pythonfmu answers fmi2OK whatever the Python slave did, and fmi2Discard for every
    step it refuses; the slave says what happened in its log: an error message means
    fmi2Error (the standard's status for misuse and bad parameters, which the
    standalone flavour answers), a warning fmi2Warning; a step the model could not do
    (\"step at t=... failed\" / \"produced non-finite values\") stays fmi2Discard."""
    fname, status, messages = call
    worst = max([status] + [s for s, _ in messages])
    if fname == "fmi2DoStep" and status == 2 and any(
            m.split(": ", 1)[-1].startswith("step at t=") for _, m in messages):
        return 2
    return worst


def compare_calls(py_record, sa_record):
    """Differences between the two flavours' calls of one case: [] if the same calls
    gave the same (effective) statuses and the same messages."""
    out = []
    py_calls, sa_calls = py_record["calls"], sa_record["calls"]
    if [c[0] for c in py_calls] != [c[0] for c in sa_calls]:
        return [f"{py_record['case']}: calls {[c[0] for c in py_calls]} != {[c[0] for c in sa_calls]}"]
    for p, s in zip(py_calls, sa_calls):
        if effective_status(p) != s[1] or p[2] != s[2]:
            out.append(f"{py_record['case']}: {p[0]}: pythonfmu {p[1]} {p[2]} / standalone {s[1]} {s[2]}")
    return out
