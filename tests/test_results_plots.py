"""Result CSV units sidecar; plot reading our, fmpy's and the SSP runner's CSVs; 150 dpi."""
import json

import numpy as np
import pytest
from fmpy.util import write_csv
from PIL import Image

from crane_cosim.cli import main
from crane_cosim.plots import hoist_interval
from crane_cosim.results_csv import read_csv, units_path
from truck_crane.signals import OUTPUTS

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
