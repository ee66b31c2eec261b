"""The one run engine of crane_cosim: drive loop, FMU session, CSV writer, staleness rule."""
import os
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cli_fixtures import crane_fmu  # noqa: F401  (session fixture)
from crane_cosim import results_csv, sweep
from crane_cosim.cli import main
from crane_cosim.drive import FmuRunError, GridError, Recorder, TimeGrid, drive
from crane_cosim.fmu_run import run_scenario_fmu
from crane_cosim.fmu_session import FmuRefused
from crane_cosim.results_csv import CsvWriter, read_csv, units_path
from crane_cosim.scenario_files import load_scenario
from crane_cosim.staleness import stale_reason
from truck_crane import api

ROOT = Path(__file__).resolve().parent.parent
SHORT = ROOT / "scenarios" / "table1_case1.toml"


# ------------------------------------------------------------------ loop
class _Counter:
    """A system whose one output is the number of steps taken, and the calls it saw."""

    def __init__(self):
        self.calls, self.steps, self.input = [], 0, None

    def step(self, time, step_size):
        self.calls.append(("step", time, step_size, self.input))
        self.steps += 1


def test_drive_sets_inputs_before_each_step_and_records_after_it():
    system = _Counter()

    class Inputs:
        def apply(self, time):
            system.input = 10 * time

    grid = TimeGrid(0.5, 0.25, 4)
    recorder = Recorder(lambda: [system.steps], [("time", float), ("steps", float)])
    assert drive(system, grid, recorder, Inputs()) == 4
    assert [c[1:] for c in system.calls] == [(0.5 + k * 0.25, 0.25, 10 * (0.5 + k * 0.25)) for k in range(4)]
    result = recorder.result()
    assert list(result["time"]) == [0.5, 0.75, 1.0, 1.25, 1.5] and list(result["steps"]) == [0, 1, 2, 3, 4]


def test_drive_ends_early_on_until_and_between_steps_on_ctrl_c():
    system = _Counter()
    recorder = Recorder(lambda: [system.steps], [("time", float), ("steps", float)])
    assert drive(system, TimeGrid(0.0, 0.1, 100), recorder, until=lambda: system.steps == 3) == 3

    class Interrupt:
        def check(self):
            if system.steps == 5:
                raise KeyboardInterrupt

    system = _Counter()
    recorder = Recorder(lambda: [system.steps], [("time", float), ("steps", float)])
    with pytest.raises(KeyboardInterrupt):
        drive(system, TimeGrid(0.0, 0.1, 100), recorder, interrupt=Interrupt())
    assert len(recorder.rows) == 6 and recorder.rows[-1] == (0.5, 5)       # whole steps only


@pytest.mark.parametrize("start, stop, step, message", [
    (0.0, 1.0, 0.0, "must be positive"), (0.0, 1.0, float("nan"), "must be positive"),
    (0.0, float("inf"), 0.1, "must be finite"), (1.0, 1.0, 0.1, "greater than the start"),
    (0.0, 1.0, 0.3, "whole number"), (0.0, 1e6, 1e-5, "at most")])
def test_time_grid_refuses_what_is_no_grid(start, stop, step, message):
    with pytest.raises(GridError, match=message):
        TimeGrid.spanning(start, stop, step)
    grid = TimeGrid.spanning(0.0, 1.0, 0.1)
    assert grid.steps == 10 and grid.time(7) == 7 * 0.1


def test_fmu_run_is_the_api_run_bit_for_bit(crane_fmu):
    """The FMU driven on the API's grid (t_k = k h, constant h) computes what the API does."""
    scenario = load_scenario(SHORT)
    scenario.duration = 2.0
    via_fmu = run_scenario_fmu(scenario, crane_fmu)
    direct = api.run_scenario(scenario)
    assert via_fmu.dtype == direct.dtype
    for name in direct.dtype.names:
        assert np.array_equal(via_fmu[name], direct[name]), name


def test_a_case_the_fmu_refuses_stops_the_run_at_its_start_with_the_fmus_message(crane_fmu):
    scenario = load_scenario(SHORT)
    scenario.parameters = dict(scenario.parameters, **{"load.mass": 39000.0, "support.mode": 1})   # on tyres
    rows = []
    with pytest.raises(FmuRunError, match=r"\(table1_case1\) stopped at t = 0 s of 10 s: .*no static equilibrium"
                       ) as raised:
        run_scenario_fmu(scenario, crane_fmu, on_row=rows.append)
    assert raised.value.messages and str(raised.value).endswith(raised.value.messages[0])
    assert [row[0] for row in rows] == [0.0]          # the row at t = 0, then the refused step


def test_a_command_that_is_no_input_is_refused_as_the_api_refuses_it(crane_fmu):
    scenario = api.Scenario("typo", commands={"hoist.speed": 0.25}, duration=0.1)
    with pytest.raises(ValueError) as by_api:
        api.run_scenario(scenario)
    with pytest.raises(ValueError) as by_fmu:
        run_scenario_fmu(scenario, crane_fmu)
    assert str(by_fmu.value) == str(by_api.value) and "'hoist.speed' is not an input" in str(by_fmu.value)


def test_errors_cross_processes_whole():
    refused = FmuRefused("crane", "fmi2DoStep", "discard", [(3, "the crane tipped over")], time=1.25)
    back = pickle.loads(pickle.dumps(refused))
    assert str(back) == str(refused) == "component 'crane': fmi2DoStep at t=1.25 s returned discard: " \
                                        "the crane tipped over"
    assert back.messages == ["the crane tipped over"] and back.time == 1.25
    error = pickle.loads(pickle.dumps(FmuRunError("stopped", ["why"])))
    assert str(error) == "stopped" and error.messages == ["why"]


# ------------------------------------------------------------------ results on disk
def test_the_csv_replaces_an_earlier_file_only_once_it_has_a_row(tmp_path):
    path = tmp_path / "result.csv"
    path.write_text("earlier\n")
    (tmp_path / "result.units.json").write_text("{}")
    (tmp_path / "support_loads.png").write_bytes(b"earlier plot")
    (tmp_path / "notes.txt").write_text("not a result")
    with pytest.raises(KeyboardInterrupt):
        with CsvWriter(path, ["time", "x"], {"time": ("s", "t")}, replaces=["support_loads.png"]) as writer:
            assert path.read_text() == "earlier\n"          # header only: not in place yet
            raise KeyboardInterrupt
    assert writer.written() == f"no row written, the earlier {path} kept"
    assert path.read_text() == "earlier\n" and (tmp_path / "support_loads.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "result.csv", "result.units.json",
                                                          "support_loads.png"]         # no temporary left
    with CsvWriter(path, ["time", "x"], {"time": ("s", "t")}, replaces=["support_loads.png"]) as writer:
        writer.write([0.0, 1.5])
        assert read_csv(path).tolist() == [(0.0, 1.5)]       # in place from the first row on
        writer.write([0.1, True])
    assert path.read_text() == "time,x\n0,1.5\n0.10000000000000001,1\n"
    assert not (tmp_path / "support_loads.png").exists() and (tmp_path / "notes.txt").exists()
    assert results_csv.read_units(path) == {"time": "s", "x": ""}
    assert writer.replaced_note() == f"replaced an earlier run's result.csv, result.units.json, 1 plot in {tmp_path}/"
    mode = os.stat(path).st_mode & 0o777
    assert mode == 0o666 & ~_umask() and os.stat(units_path(path)).st_mode & 0o777 == mode


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_typed_columns_and_the_shortest_exact_reals(tmp_path):
    path = tmp_path / "ssp.csv"
    with CsvWriter(path, ["time", "a,b", "flag", "n", "s"], types=["Real", "Real", "Boolean", "Integer", "String"],
                   number=repr) as writer:
        writer.write([0.0, 0.1, True, 3, 'say "hi"'])
    assert path.read_text() == 'time,"a,b",flag,n,s\n0.0,0.1,1,3,"say ""hi"""\n'


def test_a_run_replaces_every_file_of_the_earlier_run_and_says_so(tmp_path, capsys):
    out = tmp_path / "out"
    short = tmp_path / "short.toml"
    short.write_text(SHORT.read_text().replace("duration = 10.0", "duration = 0.5"))
    assert main(["run", str(short), "--out", str(out), "--no-progress"]) == 0
    first = capsys.readouterr().out
    assert "replaced" not in first
    plots = sorted(p.name for p in out.glob("*.png"))
    assert plots
    (out / "result.gif").write_bytes(b"GIF89a of the earlier run")
    assert main(["run", str(short), "--out", str(out), "--no-progress", "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["result.csv", "result.units.json"]
    assert f"replaced an earlier run's result.csv, result.units.json, result.gif, {len(plots)} plots in {out}/" \
        in text.splitlines()


def test_ctrl_c_before_the_first_row_keeps_the_earlier_result(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "result.csv").write_text("time,x\n0,1\n")
    (out / "support_loads.png").write_bytes(b"earlier plot")

    def interrupted(self, row):
        raise KeyboardInterrupt
    monkeypatch.setattr(results_csv.CsvWriter, "write", interrupted)
    assert main(["run", str(SHORT), "--out", str(out), "--no-progress"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"interrupted: no row written, the earlier {out / 'result.csv'} kept"]
    assert (out / "result.csv").read_text() == "time,x\n0,1\n" and (out / "support_loads.png").exists()


def test_ctrl_c_while_plotting_says_the_csv_is_whole(tmp_path, crane_fmu, monkeypatch, capsys):
    from crane_cosim import cli

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "plot_result", interrupted)
    monkeypatch.setattr(sweep, "plot_sweep", interrupted)
    short = tmp_path / "short.toml"
    short.write_text(SHORT.read_text().replace("duration = 10.0", "duration = 0.5"))
    assert main(["run", str(short), "--out", str(tmp_path / "r"), "--no-progress"]) == 130
    assert capsys.readouterr().err.splitlines() == [
        f"interrupted: 51 rows written to {tmp_path / 'r' / 'result.csv'} (the whole run), not all plots"]
    workers = {}
    monkeypatch.setattr(sweep, "_WORKER_FMUS", workers)
    try:
        assert main(["sweep", "--serial", "--boom-length", "10", "--lift-duration", "0.02", "--fmu", str(crane_fmu),
                     "--out", str(tmp_path / "s"), "--no-progress"]) == 130
    finally:
        for fmu in workers.values():
            fmu.close()
    assert capsys.readouterr().err.splitlines() == [
        f"interrupted: 1 of 1 cases written to {tmp_path / 's' / 'sweep.csv'} (the whole sweep), not all plots"]
    assert len(read_csv(tmp_path / "s" / "sweep.csv")) == 1


def test_a_plot_is_written_whole_or_not_at_all(tmp_path):
    from crane_cosim.results_csv import written_atomically
    target = tmp_path / "plot.png"
    target.write_bytes(b"earlier")
    with pytest.raises(KeyboardInterrupt):
        with written_atomically(target) as tmp:
            assert tmp.endswith(".png") and Path(tmp).parent == tmp_path
            Path(tmp).write_bytes(b"half")
            raise KeyboardInterrupt
    assert target.read_bytes() == b"earlier" and [p.name for p in tmp_path.iterdir()] == ["plot.png"]
    with written_atomically(target) as tmp:
        Path(tmp).write_bytes(b"new")
    assert target.read_bytes() == b"new" and [p.name for p in tmp_path.iterdir()] == ["plot.png"]


def _earlier_sweep(out):
    out.mkdir()
    (out / "sweep.csv").write_text("an earlier sweep\n")
    for name in sweep.SWEEP_FILES:
        (out / name).write_bytes(b"earlier plot")


@pytest.mark.parametrize("finished", [0, 1])
def test_an_interrupted_sweep_keeps_or_wholly_replaces_the_earlier_one(tmp_path, crane_fmu, monkeypatch, capsys,
                                                                       finished):
    out = tmp_path / "out"
    _earlier_sweep(out)
    evaluate, calls = sweep.evaluate_case, []

    def evaluate_then_interrupt(*args, **kwargs):
        calls.append(args)
        if len(calls) > finished:
            raise KeyboardInterrupt
        return evaluate(*args, **kwargs)
    monkeypatch.setattr(sweep, "evaluate_case", evaluate_then_interrupt)
    workers = {}            # this test's FMU instance: not counted by test_sweep's worker_info
    monkeypatch.setattr(sweep, "_WORKER_FMUS", workers)
    try:
        assert main(["sweep", "--serial", "--boom-length", "10", "12", "--lift-duration", "0.02", "--fmu",
                     str(crane_fmu), "--out", str(out), "--no-progress"]) == 130
    finally:
        for fmu in workers.values():
            fmu.close()
    err = capsys.readouterr().err.strip().splitlines()
    csv_path = out / "sweep.csv"
    if not finished:
        assert err == [f"interrupted: no case finished; the earlier {csv_path} kept"]
        assert csv_path.read_text() == "an earlier sweep\n"
        assert all((out / name).exists() for name in sweep.SWEEP_FILES)
    else:
        assert err == [f"interrupted: 1 of 2 cases written to {csv_path}; replaced an earlier run's "
                       f"sweep.csv, {len(sweep.SWEEP_FILES)} plots in {out}/"]
        assert len(read_csv(csv_path)) == 1
        assert sorted(p.name for p in out.iterdir()) == ["sweep.csv", "sweep.units.json"]


# ------------------------------------------------------------------ staleness
def test_an_fmu_built_from_the_tree_is_current_and_a_changed_byte_makes_it_stale(crane_fmu, tmp_path):
    assert stale_reason(crane_fmu) is None
    assert stale_reason(tmp_path / "none.fmu") == "missing"
    for member, change, reason in [
            ("resources/package_digests.txt", lambda t: t.replace(b"crane_fmi ", b"crane_fmi 0"), "crane_fmi differs"),
            ("resources/truck_crane/_native/source_hash.txt", lambda t: b"0" * 12 + b"\n", "other C sources")]:
        copy = tmp_path / "TruckCrane.fmu"
        with zipfile.ZipFile(crane_fmu) as src, zipfile.ZipFile(copy, "w") as dst:
            for info in src.infolist():
                data = src.read(info)
                dst.writestr(info, change(data) if info.filename == member else data)
        assert reason in stale_reason(copy), member
    shutil.copy(crane_fmu, copy)
    os.utime(copy, (0, 0))              # older than every source: file times do not matter
    assert stale_reason(copy) is None
