"""truck-crane chart: rated load = percentage of the smallest tipping load, and it holds; the
chart says what limits it, covers none of its markers, and comes as a radius x boom table."""
import math

import matplotlib.figure
import matplotlib.pyplot as plt
import pytest

from crane_cosim import chart as chart_module
from crane_cosim import chart_table
from crane_cosim.cli import main
from crane_cosim.results_csv import read_csv, read_units
from truck_crane import stability
from truck_crane.statics import EquilibriumError

from figure_checks import covered, texts


def test_chart_rated_loads_stand_and_the_tipping_loads_tip(tmp_path, capsys):
    assert main(["chart", "--boom-length", "12", "--luff-deg", "40", "70", "--only", "outriggers",
                 "--workers", "1", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "85 % of the static tipping load on outriggers" in text and "ASME B30.5" in text
    chart = read_csv(tmp_path / "chart.csv")
    assert read_units(tmp_path / "chart.csv")["rated_load"] == "kg"
    assert (tmp_path / "chart.png").read_bytes()[:4] == b"\x89PNG"
    assert len(chart) == 2 and chart["radius"][0] > chart["radius"][1]        # lower boom, larger radius
    for row in chart:
        p = {"boom.length_start": 12.0, "luff.angle_start": math.radians(row["luff_deg"]),
             "slew.angle_start": math.radians(row["governing_slew_deg"])}
        assert row["rated_load"] == pytest.approx(min(0.85 * row["tipping_load"], 16000.0))
        # statics, not the chart code: the rated load stands on four pads, 3 % over the tipping load tips
        forces = stability.static_support_forces(dict(p, **{"load.mass": row["rated_load"]}))
        assert (forces > 0).all()
        try:
            s = stability.static_support_forces(dict(p, **{"load.mass": 1.03 * row["tipping_load"]}))
            tipped = any((s[list(side)] <= 0).all() for side in stability.SIDES)   # two of a side lifted
        except EquilibriumError:
            tipped = True
        assert tipped
    assert chart["rated_load"][0] < chart["rated_load"][1]


def test_chart_bad_percentage_is_one_line_exit_2(tmp_path, capsys):
    assert main(["chart", "--tyres-percent", "120", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tyres-percent 120" in err[0]


# ---- the chart as users read it: nothing over its markers, its scope said, a table


def _row(mode, length, radius, rated, capped=False):
    return {"support.mode": float(mode), "boom.length_start": length, "luff_deg": 45.0, "radius": radius,
            "tipping_load": rated / 0.85, "governing_slew_deg": 180.0, "stability_percent": 85.0,
            "rated_load": rated, "capacity_limited": float(capped)}


#: a made-up chart: boom 8 m from 1.2 m (capped) to 6 m, boom 13 m from 3.5 m to 9 m
ROWS = [_row(m, 8.0, r, w, c) for m in (0, 1) for r, w, c in ((1.2, 16000.0, True), (2.7, 16000.0, True),
                                                              (4.0, 10000.0, False), (6.0, 5000.0, False))]
ROWS += [_row(m, 13.0, r, w) for m in (0, 1) for r, w in ((3.5, 9000.0), (6.2, 4500.0), (9.0, 2000.0))]


def test_the_chart_legend_covers_no_marker_and_the_chart_says_it_is_stability_only(monkeypatch, tmp_path):
    """The default chart (42 points, two processes: about 7 s): its legend covered the 16 t squares."""
    rows = chart_module.chart_rows(workers=2)
    kept = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda fig, *a, **k: kept.append(fig))
    monkeypatch.setattr(plt, "close", lambda *a: None)
    chart_module.plot_chart(rows, tmp_path / "chart.png")
    (fig,) = kept
    assert covered(fig) == []                    # the 16 t squares and the cap line stay visible
    words = " ".join(texts(fig).split())
    assert "boom, rope and hydraulic strength are not modelled" in words
    assert "not a structural rating" in words
    plt.close(fig)


def test_the_table_takes_at_each_radius_the_chart_point_at_or_beyond_it():
    """Never more than the chart: rated load falls with the radius, so the next point out is the safe one."""
    radii, lengths, loads, capped = chart_table.rated_table(ROWS, 0)
    assert list(radii) == [2, 3, 4, 5, 6, 7, 8, 9] and lengths == [8.0, 13.0]
    t = {(int(R), L): loads[i, j] for i, R in enumerate(radii) for j, L in enumerate(lengths)}
    assert [t[R, 8.0] for R in (2, 3, 4, 5, 6)] == [16000.0, 10000.0, 10000.0, 5000.0, 5000.0]
    assert all(math.isnan(t[R, 8.0]) for R in (7, 8, 9))               # beyond the 8 m boom's reach
    assert all(math.isnan(t[R, 13.0]) for R in (2, 3))                  # closer than its steepest luff
    assert [t[R, 13.0] for R in (4, 5, 6, 7, 8, 9)] == [4500.0, 4500.0, 4500.0, 2000.0, 2000.0, 2000.0]
    assert capped[0, 0] and not capped[1, 0]
    lines = chart_table.table_lines(ROWS, 0, "outriggers")
    assert lines[1].split() == ["radius", "[m]", "boom", "8", "m", "boom", "13", "m"]
    assert lines[2].split() == ["2", "16.00*", "-"] and lines[-1].split() == ["9", "-", "2.00"]


def test_chart_writes_the_table_prints_it_and_reports_progress_in_a_log(tmp_path, capsys, monkeypatch):
    real = chart_module.progress
    monkeypatch.setattr(chart_module, "progress", lambda *a, **k: real(*a, **dict(k, delay=0.0)))
    assert main(["chart", "--boom-length", "12", "--luff-deg", "40", "70", "--only", "outriggers",
                 "--workers", "1", "--out", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines() == ["chart: 50 % (1 of 2 points)", "chart: 100 % (2 of 2 points)"]
    chart, table = read_csv(tmp_path / "chart.csv"), read_csv(tmp_path / "chart_table.csv")
    assert read_units(tmp_path / "chart_table.csv")["boom_12m"] == "kg"
    for row in table:                  # each entry is the chart's load at the next radius out
        beyond = [c for c in chart if c["radius"] >= row["radius"]]
        assert row["boom_12m"] == min(beyond, key=lambda c: c["radius"])["rated_load"]
    printed = [line.split() for line in captured.out.splitlines()]
    assert ["radius", "[m]", "boom", "12", "m"] in printed
    assert [f"{table['radius'][0]:g}", f"{table['boom_12m'][0] / 1e3:.2f}"] in printed
