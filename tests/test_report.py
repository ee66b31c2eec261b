"""The validation report generator (crane_report) in --short mode: it runs end to end
and its key numbers hold (Table 1 case 1, the paper's slew 0, what the calibration
fitted, energy balance, natural frequencies)."""
import json
import subprocess
import sys

import pytest

from conftest import ROOT


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    subprocess.run([sys.executable, "-m", "crane_report", "--short", "--out", str(out)],
                   cwd=ROOT, check=True, capture_output=True, text=True,
                   env={**__import__("os").environ, "PYTHONPATH": str(ROOT / "fmu_src")})
    return out, json.loads((out / "validation.json").read_text())


def test_writes_report_figures_and_parameter_table(report):
    out, numbers = report
    text = (out / "validation.md").read_text()
    for title in ("Table 1", "slew 0 and support numbering", "What drives q7", "What the calibration fitted",
                  "Energy balance", "Convergence", "Natural frequencies", "dynamic factor", "tipping", "rigid rope"):
        assert title.lower() in text.lower()
    for fig in ("table1_q0", "table1_q1", "table1_q14", "paper_rope_force", "energy_balance", "dynamic_factor",
                "tipping_rear", "rope_rigid_vs_elastic"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 1000
        assert f"figures/{fig}.png" in text
    params = (out / "parameters.md").read_text()
    assert "`boom.EI_vertical`" in params and "calibrated" in params
    assert "## The calibrated defaults and why" in params and "--bounded" in params
    assert numbers["meta"]["short"] is True


def test_table1_case1_within_10_percent_of_paper(report):
    _, n = report
    errors = n["table1"]["case1_rel_error"]
    assert set(errors) == {"q8 max", "q8 min", "q14 max", "q14 min"}
    for name, e in errors.items():
        assert abs(e) < 0.10, (name, e)
    assert len(n["table1"]["targets"]) == 10


def test_the_reading_table_selects_the_adopted_slew(report):
    """Every reading keeps its numbers; the decision (slew of the best score, the model's
    own numbering within 5 % of it) is the reading the paper scenarios use."""
    _, n = report
    o = n["orientation"]
    assert len(o["readings"]) == 8
    for e in o["readings"]:
        assert set(e["errors"]) >= {"q0 min I [mm]", "q1 min I [mm]", "q7 max I [rad]", "q7 min II [rad]"}
    assert o["decided"] == o["adopted"]
    assert o["readings"][o["adopted"]]["slew"] == o["paper_slew"]
    assert o["readings"][o["adopted"]]["lifts_II"] == [] and o["readings"][0]["lifts_II"] == [0, 1]


def test_the_bounded_start_and_the_rope_force_are_reported(report):
    _, n = report
    f = n["fitted"]
    assert f["rope_peaks"]["step, case I"]["F0_w"] > 3.0
    assert f["rope_peaks"]["bounded, case I"]["start_w"] <= 1.5 * 1.01
    assert f["bounded_fit"]["hoist_speed"] <= 0.4 + 1e-9
    assert "q[8] I max" in f["cells_lost"]


def test_pendulum_damping_is_stated_apart(report):
    out, n = report
    lo, hi = n["modes"]["pendulum_damping_range"]
    assert hi < 0.01 <= n["modes"]["structural_damping_range"][0]
    assert f"{100 * lo:.2f}-{100 * hi:.2f} %" in (out / "validation.md").read_text()


def test_modal_damping_within_the_stated_ranges_on_outriggers_and_tyres(report):
    _, n = report
    tables = n["modes"]["modal_damping"]
    assert len(tables) == 3 and any(k.startswith("tyres") for k in tables)
    for label, rows in tables.items():
        kinds = [r["kind"] for r in rows]
        assert kinds.count("slewing bearing") == 1 and kinds.count("structural") >= 7, label
        for r in rows:
            assert r["f"] < 100.0
            if r["kind"] == "slewing bearing":
                assert 0.02 <= r["zeta"] <= 0.05, (label, r)
            elif r["kind"] == "structural":
                assert 0.01 <= r["zeta"] <= 0.10, (label, r)


def test_energy_balance_closes(report):
    _, n = report
    e = n["energy"]
    assert e["max_abs_input_J"] > 1e4            # the drives did real work
    assert e["residual_over_input"] < 1e-6, e


def test_frequencies_match_closed_forms(report):
    _, n = report
    cf = n["modes"]["closed_form"]
    pend = [v for k, v in cf.items() if "pendulum" in k]
    boom = [v for k, v in cf.items() if "boom bending" in k]
    assert len(pend) == 2 and len(boom) == 2
    for v in pend:
        assert abs(v["rel"]) < 0.01, v
    for v in boom:
        assert abs(v["rel"]) < 0.02, v


def test_slack_rope_factor_rises_with_speed_and_class_is_derived(report):
    _, n = report
    d = n["dynamic_factor"]
    assert all(b > a for a, b in zip(d["phi"], d["phi"][1:]))
    assert all(p > 1.0 for p in d["phi"])
    assert d["hoisting_class"] in ("HC1", "HC2", "HC3", "HC4")
    # the winch is at speed when the rope tightens
    for v, w in zip(d["speeds"], d["winch_speed_at_tightening"]):
        assert abs(w / v - 1) < 0.02
