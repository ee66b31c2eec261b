"""Result CSV units sidecar; plot reading our, fmpy's and the SSP runner's CSVs; 150 dpi;
what the plots show and that nothing is drawn over a curve."""
import json
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from fmpy.util import write_csv
from PIL import Image

from crane_cosim import plots
from crane_cosim.cli import main
from crane_cosim.plots import hoist_interval
from crane_cosim.results_csv import read_csv, units_path
from crane_cosim.scenario_files import load_scenario
from crane_cosim.summary import summarize
from truck_crane.api import run_scenario
from truck_crane.signals import OUTPUTS

from figure_checks import covered, line_labels, texts
from test_cli import SHORT


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("short")
    (out / "short.toml").write_text(SHORT)
    assert main(["run", str(out / "short.toml"), "--out", str(out), "--no-progress"]) == 0
    return out


def test_units_sidecar_names_every_column_with_its_si_unit(short_run):
    header = (short_run / "result.csv").read_text().splitlines()[0].split(",")
    units = json.loads(units_path(short_run / "result.csv").read_text())["columns"]
    assert list(units) == header
    expected = {"time": "s", **{s.name: s.unit for s in OUTPUTS}}
    assert {n: c["unit"] for n, c in units.items()} == expected
    assert units["S0.pressure"]["unit"] == "Pa" and units["S0.force"]["unit"] == "N"


def test_plots_are_150_dpi_with_the_hoist_marked(short_run):
    for png in short_run.glob("*.png"):
        dpi = Image.open(png).info["dpi"]
        assert min(dpi) >= 149.9, (png.name, dpi)
    start, stop = hoist_interval(read_csv(short_run / "result.csv"))
    assert 0.15 <= start <= 0.25 and 1.0 <= stop <= 1.45       # the scenario's pulse 0.2 .. 1.0 s


def test_plot_reads_an_fmpy_csv(short_run, tmp_path):
    ours = read_csv(short_run / "result.csv")
    # as fmpy writes it: quoted names, Booleans as True/False
    dtype = [(n, bool if n.endswith((".lifted", ".slack", ".on_ground", ".tipped", "pressure_exceeded",
                                     "at_end_stop")) else float) for n in ours.dtype.names]
    fmpy_result = np.array([tuple(r) for r in ours], dtype=dtype)
    write_csv(str(tmp_path / "fmpy.csv"), fmpy_result)
    assert '"S0.force"' in (tmp_path / "fmpy.csv").read_text().splitlines()[0]
    assert main(["plot", str(tmp_path / "fmpy.csv"), "--out", str(tmp_path / "p")]) == 0
    assert len(list((tmp_path / "p").glob("*.png"))) == 6
    back = read_csv(tmp_path / "fmpy.csv")
    assert np.array_equal(back["S0.lifted"], ours["S0.lifted"])


def test_plot_reads_an_ssp_runner_csv_with_component_prefixes(short_run, tmp_path):
    ours = read_csv(short_run / "result.csv")
    cols = ["S0.force", "S1.force", "S2.force", "S3.force", "rope.force", "q[12]"]
    lines = [",".join(["time"] + [f"Crane.{c}" for c in cols] + ["Hydraulics.cylinder.force"])]
    for row in ours:
        lines.append(",".join(repr(float(row[c])) for c in ["time"] + cols) + ",1.0")
    (tmp_path / "ssp.csv").write_text("\n".join(lines) + "\n")
    assert main(["plot", str(tmp_path / "ssp.csv"), "--out", str(tmp_path / "p")]) == 0
    assert sorted(p.stem for p in (tmp_path / "p").glob("*.png")) == ["rope_force", "support_loads"]


def test_a_csv_without_crane_plot_columns_gets_every_column_plotted(tmp_path):
    (tmp_path / "lh.csv").write_text("time,Crane.q[12],Hydraulics.cylinder.force\n0,0.8,1e5\n0.1,0.81,1.1e5\n")
    assert main(["plot", str(tmp_path / "lh.csv")]) == 0
    assert [p.name for p in tmp_path.glob("*.png")] == ["recorded_variables.png"]


def test_plot_of_a_csv_without_time_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "x.csv").write_text("a,b\n0,1\n")
    assert main(["plot", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot plot" in err[0]


# ---- what the plots show: drive windows, out-of-plane floors, nothing drawn over a curve

ROOT = Path(__file__).resolve().parent.parent
#: each shipped scenario's drive windows as its file states them (pulse start; stop + ramp)
WINDOWS = {"table1_case1": {"hoist": (0.5, 4.02)}, "slew_90": {"slew": (1.0, 11.05)},
           "overload_liftoff": {"luff": (1.0, 11.2)}, "luff_and_telescope": {"luff": (1.0, 6.92),
                                                                           "telescope": (10.0, 20.1)}}


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name in WINDOWS:
        scenario = load_scenario(ROOT / "scenarios" / f"{name}.toml")
        out[name] = scenario, run_scenario(scenario)
    return out


@pytest.fixture
def captured(monkeypatch):
    """The figures plot_result makes, kept open instead of saved: stem -> figure."""
    figures = {}

    def keep(fig, path):
        figures[Path(path).stem] = fig
        return Path(path)

    monkeypatch.setattr(plots, "_save", keep)
    yield figures
    for fig in figures.values():
        plt.close(fig)


def _plot(runs, name, tmp_path, **extra):
    scenario, result = runs[name]
    s = summarize(result, scenario.parameters, tipping=False)
    return plots.plot_result(result, tmp_path, title=name, hook_load=s.static_hook_load,
                             allowable_pressure=4e5, **extra)


@pytest.mark.parametrize("name", list(WINDOWS))
def test_event_markers_are_each_commanded_drives_window_by_its_name(runs, captured, tmp_path, name):
    _plot(runs, name, tmp_path, commands=runs[name][0].commands)
    expected = {f"{drive} {edge} ({time:.2f} s)" for drive, times in WINDOWS[name].items()
                for edge, time in zip(("start", "stop"), times)}
    for stem, fig in captured.items():
        events = {label for label in line_labels(fig) if label.endswith(" s)") and " st" in label}
        assert events == expected, (stem, events)


@pytest.mark.parametrize("name", ["slew_90", "luff_and_telescope"])
def test_run_and_demo_mark_the_scenarios_command_windows(runs, captured, tmp_path, name, capsys):
    """`truck-crane run`/`demo` plot with the scenario's commands: the windows as the file
    states them (the motion's stop lies later, where the drive has decelerated)."""
    from crane_cosim import cli
    scenario, result = runs[name]
    cli._summary_and_plots(scenario, result, tmp_path)
    expected = {f"{drive} {edge} ({time:.2f} s)" for drive, times in WINDOWS[name].items()
                for edge, time in zip(("start", "stop"), times)}
    events = {label for label in line_labels(captured["support_loads"]) if label.endswith(" s)") and " st" in label}
    assert events == expected, events


@pytest.mark.parametrize("name", ["slew_90", "overload_liftoff"])
def test_without_its_scenario_the_markers_follow_each_drives_own_motion(runs, captured, tmp_path, name):
    """A CSV plotted without its scenario: the drive that moved, never a hoist that did not."""
    _plot(runs, name, tmp_path)
    (drive, (start, stop)), = WINDOWS[name].items()
    labels = line_labels(captured["support_loads"])
    assert not [label for label in labels if "hoist" in label], labels
    found = {label.split(" (")[0]: float(label.split("(")[1].split(" s")[0]) for label in labels
             if label.startswith(drive)}
    assert found[f"{drive} start"] == pytest.approx(start, abs=0.1)
    assert stop <= found[f"{drive} stop"] <= stop + 2.0       # the drive decelerates after its command


def test_out_of_plane_panels_of_a_planar_lift_say_below_instead_of_plotting_round_off(runs, captured, tmp_path):
    _plot(runs, "table1_case1", tmp_path)
    across = captured["load_sway"].axes[1]
    assert across.get_ylim() == pytest.approx((-0.01, 0.01))
    assert "below 0.01 deg throughout" in across.get_title(loc="left")
    horizontal = captured["boom_deflection"].axes[1]
    assert "slewing plane" in horizontal.get_ylabel() and horizontal.get_ylim() == pytest.approx((-1.0, 1.0))
    assert "below 1 mm throughout" in horizontal.get_title(loc="left")
    # slewing, the load does swing across the boom plane: plotted at its own scale
    captured.clear()
    _plot(runs, "slew_90", tmp_path)
    across = captured["load_sway"].axes[1]
    assert np.ptp(across.get_ylim()) > 10 and "below" not in texts(captured["load_sway"])


@pytest.mark.parametrize("name", ["table1_case1", "slew_90", "overload_liftoff"])
def test_no_legend_note_or_inset_covers_a_curve_or_a_marker(runs, captured, tmp_path, name):
    _plot(runs, name, tmp_path, warning="STATICALLY UNSTABLE: a test")
    assert len(captured) == 6
    for stem, fig in captured.items():
        assert covered(fig) == [], stem
        assert "STATICALLY UNSTABLE: a test" in texts(fig)


def test_recorded_variables_have_their_units_and_no_blank_band(tmp_path, captured):
    (tmp_path / "lh.csv").write_text("time,Crane.q[12],Hydraulics.cylinder.force,Controller.valve.command,Mystery.x\n"
                                     "0,0.8,1e5,0,1\n0.1,0.81,1.1e5,0.1,2\n0.2,0.83,1.2e5,0.2,1\n")
    assert main(["plot", str(tmp_path / "lh.csv")]) == 0
    fig = captured["recorded_variables"]
    axes = [ax for ax in fig.axes if ax.get_ylabel()]
    assert [ax.get_ylabel() for ax in axes] == ["Crane.q[12]\n[rad]", "Hydraulics.cylinder.force\n[N]",
                                                "Controller.valve.command\n[1]", "Mystery.x\n[unit unknown]"]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    gap = fig._suptitle.get_window_extent(renderer).y0 - max(ax.get_window_extent(renderer).y1 for ax in axes)
    assert 0 < gap < 0.25 * fig.dpi, gap                     # under a quarter inch between title and plots


def _sweep_table():
    """Boom 12/16 m x luff 30/50 deg at 3 t; boom 16 m at 30 deg statically unstable."""
    rows = []
    for L in (12.0, 16.0):
        for a in (30.0, 50.0):
            unstable = L == 16.0 and a == 30.0
            rows.append((L, math.radians(a), 20.0 - L / 2 - a / 10, 0.0 if unstable else 1.0,
                         2500.0 if unstable else 9000.0 - 200 * L + 50 * a, 0.0, 1e4))
    names = ["boom.length_start", "luff.angle_start", "radius", "statically_stable", "tipping_load",
             "rated_load", "min_dynamic_support"]
    table = np.array(rows, dtype=[(n, float) for n in names])
    table["rated_load"] = 0.85 * table["tipping_load"]
    return table


def test_sweep_plots_name_the_grid_and_mark_unstable_cases_only_where_the_load_matters(tmp_path, captured):
    plots.plot_sweep(_sweep_table(), tmp_path)
    assert sorted(captured) == ["min_dynamic_support", "rated_load_chart", "tipping_load"]
    for stem, fig in captured.items():
        heading = fig.axes[0].get_title()
        assert "boom 12, 16 m x luff 30, 50 deg" in heading and "load 3 t" in heading, (stem, heading)
        crosses = [label for label in line_labels(fig) if label.startswith("statically unstable")]
        assert len(crosses) == (0 if stem == "rated_load_chart" else 1), (stem, crosses)
        assert covered(fig) == [], stem
