"""Console and help as an installed user meets them (issue 25, items 13-15): --version,
help that cites only what pip installs, option errors in the option's own unit,
shipped names for `run` and `ssp run`, and the pythonfmu version check as one line."""
import os
import re
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest

from crane_cosim import cli, shipped

ROOT = Path(__file__).resolve().parent.parent
VERBS = ["demo", "run", "sweep", "plot", "build", "chart", "animate", "params"]


def cli_run(*args, cwd=None, env=None, timeout=60):
    return subprocess.run([sys.executable, "-m", "crane_cosim", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout,
                          env=dict(os.environ, PYTHONPATH=str(ROOT / "fmu_src"), **(env or {})))


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def test_version_is_the_installed_distributions():
    done = cli_run("--version")
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[:2] == ["truck-crane", version("truck-crane-fmu")]


def test_calibration_help_prints_help_and_does_not_calibrate():
    done = subprocess.run([sys.executable, "-m", "truck_crane.calibration", "--help"], capture_output=True,
                          text=True, timeout=30, env=dict(os.environ, PYTHONPATH=str(ROOT / "fmu_src")))
    assert done.returncode == 0 and done.stdout.startswith("usage: python -m truck_crane.calibration")
    assert "--bounded" in done.stdout
    # no fit step ran (each logs "EI_v <value> ..."), nothing was fitted
    assert not re.search(r"EI_v \d", done.stdout + done.stderr) and "fitted:" not in done.stdout


@pytest.mark.parametrize("verb", VERBS)
def test_help_cites_nothing_pip_does_not_install(verb, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main([verb, "--help"])
    out = capsys.readouterr().out
    assert stop.value.code == 0 and "usage:" in out
    for absent in ("README", "docs/", ".md", "build_fmu.py"):
        assert absent not in out, f"{verb} --help cites {absent}"


def test_run_help_shows_the_scenario_format_and_where_the_names_are(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    out = capsys.readouterr().out
    assert '"load.mass" = 3000.0' in out and "[commands.\"hoist.speed_cmd\"]" in out
    assert "truck-crane params" in out


@pytest.mark.parametrize("args, option, unit", [
    (["--luff-deg", "30", "100"], "--luff-deg 100", "deg"),
    (["--slew-deg", "-9000"], "--slew-deg -9000", "deg"),
    (["--boom-length", "30"], "--boom-length 30", "m"),
    (["--load-mass", "-3"], "--load-mass -3", "kg"),
])
def test_sweep_axis_error_names_the_option_in_its_unit(args, option, unit, capsys):
    assert cli.main(["sweep", *args]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith(f"error: {option}: outside the allowed range [")
    assert line.split("]")[1].split()[0] == unit
    assert "1.745" not in line and "= " not in line       # not the SI parameter in radians


def test_sweep_luff_range_is_the_parameters_in_degrees(capsys):
    import math
    import tomllib
    table = tomllib.loads((ROOT / "fmu_src/truck_crane/data/ad16.toml").read_text())
    lo, hi = (math.degrees(table["luff"]["angle_start"][k]) for k in ("min", "max"))
    # the option's range: the parameter's own, or narrower by the boom's angle limits
    assert cli.main(["sweep", "--luff-deg", "100"]) == 2
    got = re.search(r"\[(\S+), (\S+)\] deg", capsys.readouterr().err)
    assert lo - 1e-3 <= float(got.group(1)) < float(got.group(2)) <= hi + 1e-3


def test_unknown_scenario_parameter_points_at_params_not_docs(tmp_path):
    path = tmp_path / "x.toml"
    path.write_text('name = "x"\nduration = 0.1\n[parameters]\n"load.mas" = 3.0\n')
    done = cli_run("run", str(path), "--out", str(tmp_path / "o"))
    line = one_error_line(done.stderr)
    assert done.returncode == 2
    assert "truck-crane params" in line and "did you mean 'load.mass'" in line and "docs/" not in line


def test_a_folder_named_like_a_shipped_scenario_does_not_shadow_it(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "slew_90").mkdir()              # e.g. an earlier run's --out slew_90
    assert cli._resolve_scenario_path("slew_90") == shipped.scenario_dir() / "slew_90.toml"
    assert "the shipped scenario" in capsys.readouterr().err
    (tmp_path / "mine").mkdir()
    with pytest.raises(cli.UsageError, match="mine: a folder, not a scenario file"):
        cli._resolve_scenario_path("mine")
    (tmp_path / "slew_90.toml").write_text("")  # an explicit file path is the file
    assert cli._resolve_scenario_path("slew_90.toml") == Path("slew_90.toml")


def test_ssp_bare_shipped_name_is_the_built_package(tmp_path, monkeypatch):
    monkeypatch.setenv("TRUCK_CRANE_DIST", str(tmp_path / "dist"))
    (tmp_path / "dist").mkdir()
    (tmp_path / "dist" / "tyres.ssp").write_bytes(b"")
    assert shipped.resolve_package("tyres") == str(tmp_path / "dist" / "tyres.ssp")
    with pytest.raises(shipped.ShippedNameError) as missing:
        shipped.resolve_package("load_limiter")
    assert "`truck-crane build`" in str(missing.value) and "build_fmu.py" not in str(missing.value)
    with pytest.raises(shipped.ShippedNameError, match="shipped: load_limiter, luff_hydraulics, tyres"):
        shipped.resolve_package("no_such_system")


def test_ssp_a_folder_named_like_a_shipped_package(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TRUCK_CRANE_DIST", str(tmp_path / "dist"))
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dist").mkdir()
    (tmp_path / "dist" / "tyres.ssp").write_bytes(b"")
    (tmp_path / "tyres").mkdir()                    # no package: e.g. an output folder
    assert shipped.resolve_package("tyres") == str(tmp_path / "dist" / "tyres.ssp")
    assert "the shipped package" in capsys.readouterr().err
    (tmp_path / "tyres" / "SystemStructure.ssd").write_text("")   # a package folder: explicit, itself
    assert shipped.resolve_package("tyres") == "tyres"
    assert "the package folder ./tyres, not the shipped" in capsys.readouterr().err


@pytest.mark.parametrize("package", ["luff_hydraulics", "dist-of-nowhere/luff_hydraulics.ssp"])
def test_ssp_missing_package_names_truck_crane_build(package, tmp_path):
    done = cli_run("ssp", "run", package, cwd=tmp_path, env={"TRUCK_CRANE_DIST": str(tmp_path / "dist")})
    line = one_error_line(done.stderr)
    assert done.returncode == 2 and "`truck-crane build`" in line and "build_fmu.py" not in line


def test_ssp_source_folder_hint_says_truck_crane_build():
    done = cli_run("ssp", "check", str(ROOT / "ssp" / "luff_hydraulics"))
    line = one_error_line(done.stderr)
    assert done.returncode == 2 and "run `truck-crane build`" in line and "build_fmu.py" not in line


def test_another_pythonfmu_version_is_one_line_not_a_traceback(tmp_path):
    # the check runs before anything is built: cheap, and nothing lands in --dest
    code = ("import sys, pythonfmu; pythonfmu.__version__ = '0.6.9'; from crane_cosim import cli; "
            f"sys.exit(cli.main(['build', '--dest', {str(tmp_path)!r}, '--only', 'LuffHydraulics']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, PYTHONPATH=str(ROOT / "fmu_src")))
    line = one_error_line(done.stderr)
    assert done.returncode == 1 and "pythonfmu 0.6.9 is installed" in line
    assert not list(tmp_path.glob("*.fmu"))
