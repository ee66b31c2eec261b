"""truck-crane command line: demo, run (api and fmu engines), plot, errors, help."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from truck_crane.parameters import resolve_parameters

from cli_fixtures import crane_fmu  # noqa: F401  (session fixture)
from crane_cosim.cli import main
from crane_cosim.plots import RESULT_PLOTS
from crane_cosim.results_csv import read_csv
from crane_cosim.scenario_files import load_scenario
from truck_crane import api

ROOT = Path(__file__).resolve().parent.parent
SHORT = """name = "short_lift"
duration = 1.5
output_interval = 0.01
[parameters]
"load.lift_case" = 1
"load.mass" = 3000.0
[commands."hoist.speed_cmd"]
pulse = { start = 0.2, stop = 1.0, value = 0.25, ramp = 0.02 }
[commands."slew.speed_cmd"]
times = [0.0, 0.5, 1.0]
values = [0.0, 0.0, 0.05]
"""


def as_matrix(a):
    return np.column_stack([a[n].astype(float) for n in a.dtype.names])


def test_demo_writes_csv_plots_and_a_summary_of_its_outputs(tmp_path, crane_fmu, capsys):
    assert main(["demo", "--out", str(tmp_path / "out"), "--fmu", str(crane_fmu), "--no-progress"]) == 0
    text = capsys.readouterr().out
    out = tmp_path / "out"
    for name in RESULT_PLOTS:
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = read_csv(out / "result.csv")
    assert len(r) == 1001 and r["time"][-1] == pytest.approx(10.0)
    peak = max(r[f"S{i}.force"].max() for i in range(4))
    p = resolve_parameters({"load.mass": 3000.0})
    factor = r["rope.force"].max() / ((3000.0 + p["load.hook_mass"]) * p["environment.gravity"])
    lifted = any(r[f"S{i}.lifted"].max() > 0 for i in range(4))
    assert f"peak support load      {peak / 1e3:10.2f} kN" in text
    assert f"min stability margin   {r['stability.margin'].min():10.4f}" in text
    assert f"dynamic factor         {factor:10.4f}" in text
    assert "statically stable" in text and "load clear of ground   hanging from t = 0" in text
    assert f"support lift-off       {'yes' if lifted else 'no':>10}" in text
    assert 1.0 < factor < 1.3            # hoisting a hanging load: a modest dynamic factor


@pytest.fixture
def short_file(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


def test_run_api_engine_is_run_scenario(tmp_path, short_file):
    assert main(["run", str(short_file), "--out", str(tmp_path / "a"), "--no-plots", "--no-progress"]) == 0
    via_cli = read_csv(tmp_path / "a" / "result.csv")
    direct = api.run_scenario(load_scenario(short_file))
    assert via_cli.dtype.names == direct.dtype.names
    assert np.array_equal(as_matrix(via_cli), as_matrix(direct))


def test_run_fmu_engine_matches_run_scenario(tmp_path, short_file, crane_fmu):
    assert main(["run", str(short_file), "--engine", "fmu", "--fmu", str(crane_fmu),
                 "--out", str(tmp_path / "f"), "--no-progress"]) == 0
    via_fmu = as_matrix(read_csv(tmp_path / "f" / "result.csv"))
    direct = as_matrix(api.run_scenario(load_scenario(short_file)))
    scale = np.maximum(np.abs(direct).max(axis=0), 1e-300)
    assert np.abs(via_fmu - direct).max(axis=0).max() <= 1e-9 * scale.max()
    assert (np.abs(via_fmu - direct) / scale).max() <= 1e-9
    assert (tmp_path / "f" / "support_loads.png").exists()


def test_plot_verb(tmp_path, short_file):
    assert main(["run", str(short_file), "--out", str(tmp_path), "--no-plots", "--no-progress"]) == 0
    assert main(["plot", str(tmp_path / "result.csv"), "--out", str(tmp_path / "p")]) == 0
    assert sorted(p.stem for p in (tmp_path / "p").glob("*.png")) == sorted(RESULT_PLOTS)


def test_interrupt_leaves_a_valid_truncated_csv(tmp_path, short_file, monkeypatch):
    from crane_cosim import results_csv
    original = results_csv.CsvWriter.write

    def write(self, row):
        if self.rows == 40:
            raise KeyboardInterrupt
        original(self, row)
    monkeypatch.setattr(results_csv.CsvWriter, "write", write)
    assert main(["run", str(short_file), "--out", str(tmp_path), "--no-plots", "--no-progress"]) == 130
    r = read_csv(tmp_path / "result.csv")
    assert len(r) == 40 and np.allclose(np.diff(r["time"]), 0.01)


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "crane_cosim", *args], capture_output=True, text=True,
                          cwd=cwd, env={"PYTHONPATH": str(ROOT / "fmu_src"), "PATH": "/usr/bin:/bin"})


@pytest.mark.parametrize("content, message", [
    (SHORT.replace("values = [0.0, 0.0, 0.05]", "values = [0.0, 0.05]"),
     'commands."slew.speed_cmd".values must have as many entries as times (3), got 2'),
    (SHORT.replace("times = [0.0, 0.5, 1.0]", "times = [0.0, 1.5, 1.0]"),
     'commands."slew.speed_cmd".times must be a list of increasing numbers'),
    (SHORT.replace('"load.mass" = 3000.0', '"load.mass" = -5.0'),
     "parameter load.mass = -5.0 is outside the allowed range"),
    ("duration = [", "not valid TOML"),
])
def test_errors_are_one_line_and_exit_2(tmp_path, content, message):
    path = tmp_path / "x.toml"
    path.write_text(content)
    done = cli("run", str(path), "--out", str(tmp_path / "o"))
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and done.stderr.startswith(f"error: {path}" if "parameter" not in message
                                                                  else "error: parameter")
    assert message in done.stderr and "Traceback" not in done.stderr


def test_missing_scenario_file(tmp_path):
    done = cli("run", str(tmp_path / "nothing.toml"))
    assert done.returncode == 2 and done.stderr.startswith("error: ") and done.stderr.count("\n") == 1


@pytest.mark.parametrize("verb", ["demo", "run", "sweep", "plot", "build", "ssp", "chart", "animate"])
def test_help_on_every_verb(verb):
    done = cli(verb, "--help")
    assert done.returncode == 0 and "usage:" in done.stdout


def test_ssp_verb_delegates_to_the_ssp_runner(tmp_path):
    done = cli("ssp", "check", str(tmp_path / "none.ssp"))
    assert done.returncode == 2 and done.stderr.startswith("error: ")
