"""The command line under failure: runs that stop early, Ctrl-C, a full disk.

Every case runs ``python -m crane_cosim`` in a subprocess, as a user would: what must
hold is the exit status, one line on stderr, and result files whose every line is a
whole row.
"""
import os
import random
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cli_fixtures import crane_fmu  # noqa: F401  (session fixture)

ROOT = Path(__file__).resolve().parent.parent
N_COLUMNS = None


def cli(*args, cwd, preexec_fn=None, timeout=None, signal_after=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "fmu_src"))
    argv = [sys.executable, "-m", "crane_cosim", *map(str, args)]
    if signal_after is not None:         # SIGINT to the process group, as a terminal's Ctrl-C
        argv = ["timeout", "--preserve-status", "-k", "60", "-s", "INT", str(signal_after), *argv]
    return subprocess.run(argv, capture_output=True, text=True, cwd=cwd, env=env,
                          preexec_fn=preexec_fn, timeout=timeout or 600)


def whole_rows(path):
    """(rows, last time) of a result CSV after checking that every line is a whole row."""
    text = Path(path).read_text()
    assert text.endswith("\n"), "last line cut"
    lines = text.splitlines()
    width = len(lines[0].split(","))
    assert all(len(line.split(",")) == width for line in lines[1:]), "a row with missing fields"
    rows = [list(map(float, line.split(","))) for line in lines[1:]]
    return len(rows), (rows[-1][0] if rows else None)


TIPPING = """name = "tip"
description = "luffing a 5.5 t load down until the crane tips"
duration = 10.0
output_interval = 0.01
[parameters]
"load.mass" = 5500.0
"boom.length_start" = 14.0
"luff.angle_start" = 0.9
[commands."luff.speed_cmd"]
pulse = { start = 0.5, stop = 10.0, value = -0.1, ramp = 0.1 }
"""


@pytest.mark.parametrize("engine", ["fmu", "api"])
def test_a_run_that_tips_is_an_error_with_its_rows_kept(tmp_path, crane_fmu, engine):
    (tmp_path / "tip.toml").write_text(TIPPING)
    p = cli("run", "tip.toml", "--engine", engine, "--fmu", crane_fmu, "--out", "out", "--no-plots",
            "--no-progress", cwd=tmp_path)
    assert p.returncode == 1, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "tipped over" in lines[0], p.stderr
    rows, last = whole_rows(tmp_path / "out" / "result.csv")
    assert f"{rows} rows written" in lines[0]
    assert 1.0 < last < 10.0 and rows == round(last / 0.01) + 1      # every step up to the tip


def _interrupt_times():
    rng = random.Random(14)          # reproducible "random" moments over start-up and run
    return [round(rng.uniform(0.2, 4.0), 2) for _ in range(6)]


@pytest.mark.parametrize("engine, after", [(e, t) for e, t in zip(["fmu", "api"] * 3, _interrupt_times())])
def test_ctrl_c_ends_with_130_one_line_and_whole_rows(tmp_path, crane_fmu, engine, after):
    p = cli("run", ROOT / "scenarios" / "luff_and_telescope.toml", "--engine", engine, "--fmu", crane_fmu,
            "--out", "out", "--no-plots", "--no-progress", cwd=tmp_path, signal_after=after)
    csv = tmp_path / "out" / "result.csv"
    if p.returncode == 0:                       # finished before the signal
        assert whole_rows(csv)[0] == 3001
        return
    assert p.returncode == 130, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted"), p.stderr
    if csv.exists():
        rows, _ = whole_rows(csv)
        if "rows written" in lines[0]:
            assert f"{rows} rows written" in lines[0]


def _file_size_limit(limit):
    def apply():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


@pytest.mark.parametrize("engine", ["fmu", "api"])
def test_a_full_disk_is_one_line_and_no_half_row(tmp_path, crane_fmu, engine):
    limit = 1_000_000     # above every file the FMU extracts, below the 1.3 MB result
    p = cli("run", ROOT / "scenarios" / "table1_case1.toml", "--engine", engine, "--fmu", crane_fmu,
            "--out", "out", "--no-plots", "--no-progress", cwd=tmp_path, preexec_fn=_file_size_limit(limit))
    assert p.returncode == 1, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "File too large" in lines[0] and "whole rows" in lines[0], p.stderr
    csv = tmp_path / "out" / "result.csv"
    rows, _ = whole_rows(csv)
    assert rows > 100 and csv.stat().st_size <= limit
    assert f"the {rows} whole rows" in lines[0]


def test_an_interrupted_sweep_writes_the_cases_it_finished(tmp_path, crane_fmu):
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.csv").write_text("an older sweep\n")
    p = cli("sweep", "--serial", "--boom-length", 8, 10, 12, 14, 16, "--luff-deg", 40, 50, 60, 70,
            "--load-mass", 1000, 2000, 3000, "--fmu", crane_fmu, "--out", out, "--no-progress",
            "--lift-duration", 10.0, cwd=tmp_path, signal_after=6)
    if p.returncode == 0:
        pytest.skip("the sweep finished before the signal")     # machine much faster than ours
    assert p.returncode == 130, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted"), p.stderr
    if lines[0] == "interrupted":                          # before the sweep began (imports)
        return
    if "no case finished" in lines[0]:
        # an interrupt keeps what was there, and the message says so
        assert (out / "sweep.csv").read_text() == "an older sweep\n"
        assert f"the earlier {out / 'sweep.csv'} kept" in lines[0]
    else:
        rows, _ = whole_rows(out / "sweep.csv")
        assert f"{rows} of 60 cases written" in lines[0]


@pytest.fixture(scope="module")
def tyres_ssp(project_build):
    return project_build / "tyres.ssp"      # the session's build (tests/project_build.py)


def test_a_full_disk_in_ssp_run_is_one_line_and_no_half_row(tmp_path, tyres_ssp):
    # above every file the package extracts (TruckCrane.fmu, stored: 2.3 MB), below the
    # 150 s result (3.2 MB)
    limit = 3_000_000
    p = cli("ssp", "run", tyres_ssp, "-o", "out.csv", "--no-progress", "--stop", 150, cwd=tmp_path,
            preexec_fn=_file_size_limit(limit))
    assert p.returncode == 1, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "File too large" in lines[0], p.stderr
    rows, last = whole_rows(tmp_path / "out.csv")
    assert rows > 1000 and last < 150.0 and (tmp_path / "out.csv").stat().st_size <= limit


@pytest.mark.parametrize("option, value", [("--step", "inf"), ("--step", "nan"), ("--step", "1e-12"),
                                           ("--stop", "inf")])
def test_ssp_run_refuses_steps_and_stop_times_it_cannot_run(tmp_path, tyres_ssp, option, value):
    p = cli("ssp", "run", tyres_ssp, "-o", "out.csv", "--no-progress", option, value, cwd=tmp_path)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and lines[0].startswith("error:"), p.stderr
    assert value in lines[0] or "steps" in lines[0]


def _cluster_start_times(n=4, seed=20261215):
    # the embedded LocalCluster starts about 0.7-1.5 s after launch on the 2-core
    # reference machine (imports first); the old code lost a Ctrl-C there (rc 0)
    rng = random.Random(seed)
    return sorted(round(rng.uniform(0.5, 1.8), 2) for _ in range(n))


@pytest.mark.parametrize("after", _cluster_start_times())
def test_ctrl_c_while_the_dask_cluster_starts_is_taken(tmp_path, crane_fmu, after):
    out = tmp_path / "out"
    t0 = time.monotonic()
    p = cli("sweep", "--boom-length", 8, 10, 12, 14, "--luff-deg", 50, "--load-mass", 1000, "--workers", 2,
            "--lift-duration", 2.0, "--fmu", crane_fmu, "--out", out, "--no-progress", cwd=tmp_path,
            signal_after=after)
    wall = time.monotonic() - t0
    if p.returncode == 0 and wall < after:
        pytest.skip("the sweep finished before the signal")      # a much faster machine
    assert p.returncode == 130, f"rc {p.returncode} after {wall:.1f} s, signal at {after} s: {p.stderr}"
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted"), p.stderr
    if (out / "sweep.csv").exists():
        rows, _ = whole_rows(out / "sweep.csv")
        assert f"{rows} of 4 cases written" in lines[0] or lines[0] == "interrupted", lines[0]
    else:
        assert "no case finished" in lines[0] or lines[0] == "interrupted", lines[0]
