"""What the pythonfmu FMUs leave behind per instance, in a C host without Python
(tests/cycle_host.c; issue 23 item 10).

pythonfmu 0.7.0's findClass() leaks, per instantiation, a list of the __mro__ of every
class in the slave script's re-run namespace and the repr of each entry with its bytes,
and its log buffer keeps the text of every message it passed on. The project keeps that
namespace down to one stand-in class (crane_fmi.pythonfmu_compat) and queues no message
while pythonfmu would drop it (the host's logging off). bench/bench_memory.py measures
the resident set over 5,000 cycles (after the fixes, on a shared machine: 0.65 kB per
cycle for TruckCrane in this C host, 0.66 kB in an fmpy host; before: 5.0 kB in both).

Here: 300 cycles with PYTHONMALLOC=malloc, so that glibc's bytes in use count every
Python object without pymalloc's arenas (measured: 0.98 kB per cycle after the fixes,
5.4 kB before; the bound is 2.5 kB, twice and a half the figure after, half the one
before).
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
from tools import need

TESTS = Path(__file__).resolve().parent
#: bytes in use per create/free cycle (kB), after 50 cycles of warm-up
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
    res = subprocess.run([str(c_host(tmp_path, "cycle_host.c")), str(binary), uri, guid, "50", "300"],
                         capture_output=True, text=True, env=env, timeout=120)
    assert res.returncode == 0, (res.returncode, res.stderr[-2000:])
    f = figures(res.stdout)
    per_cycle = (f["malloc_kb_after"] - f["malloc_kb_after_warmup"]) / f["cycles"]
    print(f"\n{f['cycles']} cycles: {per_cycle:.2f} kB in use per cycle "
          f"(RSS {(f['rss_kb_after'] - f['rss_kb_after_warmup']) / f['cycles']:.2f} kB)")
    assert f["malloc_kb_after_warmup"] > 0 and per_cycle < MAX_KB_PER_CYCLE
