"""What the pythonfmu FMUs leave behind per instance in a C host without Python
(tests/cycle_host.c), and at exit in an fmpy host (issue 23 items 10 and 6).

pythonfmu 0.7.0's findClass() leaks, per instantiation, a list of the __mro__ of every
class in the slave script's re-run namespace and the repr of each entry with its bytes,
and its log buffer keeps the text of every message it passed on. The project keeps that
namespace down to one stand-in class (crane_fmi.pythonfmu_compat) and queues no message
while pythonfmu would drop it (the host's logging off). bench/bench_memory.py measures
the resident set over 5,000 cycles (after the fixes, on a shared machine: 0.65 kB per
cycle for TruckCrane in this C host, 0.66 kB in an fmpy host; before: 5.0 kB in both).

Here: 200 cycles with PYTHONMALLOC=malloc, so that glibc's bytes in use count every
Python object without pymalloc's arenas (measured: 0.91 kB per cycle after the fixes,
5.6 kB before; the bound is 2.5 kB, under three times the figure after, under half the
one before).

At exit() pythonfmu's library released its interpreter state a second time, after
glibc had run its static destructors: a write into freed memory, reported by a later
free() as "corrupted unsorted chunks" or "corrupted double-linked list" (rc 134, in
numpy's libgfortran clean-up; 2 of 5 runs of 60 cycles with PYTHONMALLOC=malloc, and a
5,000-cycle run of bench_memory without it). The shim now drops that state first
(fmi2_shim.c, finalize_inner_first), and stays loaded once it loaded pythonfmu's
library (which never unloads), so that a host unloading the FMU before its exit (fmpy's
freeInstance) keeps that handler; memcheck sees one instance's life, its unloading and
the exit in an fmpy host (the same handler, registered the same way, serves a C host,
which unloads nothing before its exit).
"""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from cli_fixtures import crane_fmu  # noqa: F401  (session fixture: TruckCrane built once)
from crane_fmi import shim_build
from standalone_truck_crane_lib import flavour_dirs  # noqa: F401  (session fixture)
from tools import need, need_tool

TESTS = Path(__file__).resolve().parent
#: bytes in use per create/free cycle (kB), after 30 cycles of warm-up
MAX_KB_PER_CYCLE = 2.5

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a linux64 C host")


def c_host(tmp_path: Path, source: str) -> Path:
    cc = shim_build.compiler("linux64")
    need(cc, "no C compiler for the C host")
    exe = tmp_path / Path(source).stem
    subprocess.run([cc, "-O1", "-g", "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                    str(TESTS / source), "-ldl", "-pthread"], check=True)
    return exe


def extracted(fmu: Path, folder: Path):
    """(binary, resource URI, GUID) of ``fmu`` extracted into ``folder``."""
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    guid, identifier, _ = shim_build._identity((folder / "modelDescription.xml").read_bytes())
    return folder / "binaries" / "linux64" / f"{identifier}.so", (folder / "resources").as_uri(), guid


def figures(stdout: str) -> dict:
    return {k: int(v) for k, v in (f.split("=") for f in stdout.split())}


def test_create_free_cycles_leave_under_a_few_hundred_bytes_each(crane_fmu, tmp_path):
    binary, uri, guid = extracted(crane_fmu, tmp_path / "fmu")
    env = dict(os.environ, PYTHONMALLOC="malloc")
    res = subprocess.run([str(c_host(tmp_path, "cycle_host.c")), str(binary), uri, guid, "30", "200"],
                         capture_output=True, text=True, env=env, timeout=120)
    assert res.returncode == 0, (res.returncode, res.stderr[-2000:])
    f = figures(res.stdout)
    per_cycle = (f["malloc_kb_after"] - f["malloc_kb_after_warmup"]) / f["cycles"]
    print(f"\n{f['cycles']} cycles: {per_cycle:.2f} kB in use per cycle "
          f"(RSS {(f['rss_kb_after'] - f['rss_kb_after_warmup']) / f['cycles']:.2f} kB)")
    assert f["malloc_kb_after_warmup"] > 0 and per_cycle < MAX_KB_PER_CYCLE


def invalid_accesses(report: str) -> list:
    """valgrind's Invalid read/write/free records whose first frame outside the C
    library and the dynamic loader is in pythonfmu's library, the shim or the host
    (the loader's own strncmp reads are valgrind's false positives)."""
    import re
    system = ("libc.so", "vgpreload", "ld-linux", "rtld", "dl-", "strcmp-", "libstdc++")
    records, current = [], None
    for line in report.splitlines():
        body = re.sub(r"^==\d+== ?", "", line).strip()
        if body.startswith(("Invalid read", "Invalid write", "Invalid free", "Mismatched")):
            current = [body]
            records.append(current)
        elif current is not None and re.match(r"(at|by) 0x", body):
            current.append(body)
        elif not body:
            current = None
    return [r[:6] for r in records
            if any(x in next((f for f in r[1:] if not any(s in f for s in system)), "")
                   for x in ("pythonfmu-export", "CraneController.so", "cycle_host"))]


#: an fmpy host: one instance, freed (fmpy unloads the binary then), a normal exit
FMPY_HOST = """
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
md = read_model_description(sys.argv[1] + "/modelDescription.xml")
s = FMU2Slave(guid=md.guid, unzipDirectory=sys.argv[1], modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="m")
s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
s.doStep(0.0, 0.01); s.terminate(); s.freeInstance()
print("done", flush=True)
"""


def test_an_fmpy_host_that_unloads_the_fmu_exits_clean_under_memcheck(flavour_dirs, tmp_path):
    valgrind = need_tool("valgrind", why="runs the Python host under memcheck")
    folder = tmp_path / "fmu"
    extracted(flavour_dirs["pythonfmu"] / "CraneController.fmu", folder)
    env = dict(os.environ, PYTHONMALLOC="malloc")
    python = os.path.realpath(sys.executable)       # not a launcher script: memcheck runs this one
    res = subprocess.run([valgrind, "--num-callers=30", "--leak-check=no", python, "-c", FMPY_HOST, str(folder)],
                         capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0 and "done" in res.stdout, (res.returncode, res.stderr[-3000:])
    assert not invalid_accesses(res.stderr), invalid_accesses(res.stderr)
