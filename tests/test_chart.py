"""truck-crane chart: rated load = percentage of the smallest tipping load, and it holds."""
import math

import pytest

from crane_cosim.cli import main
from crane_cosim.results_csv import read_csv, read_units
from truck_crane import stability
from truck_crane.statics import EquilibriumError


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
