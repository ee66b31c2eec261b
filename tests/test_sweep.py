"""Stability sweeps: dask cluster == serial, worker FMU reuse, rated-load chart, CLI."""
import math

import numpy as np
import pytest

from cli_fixtures import crane_fmu  # noqa: F401  (session fixture)
from crane_cosim.cli import main
from crane_cosim.results_csv import read_csv
from crane_cosim.sweep import grid_cases, run_sweep
from truck_crane import stability

LIFT = 0.6          # s of the slack-rope lift per case: enough for an equality check, fast


def _nan_as_none(rows):
    return [{k: None if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()} for r in rows]


def test_cluster_of_two_workers_gives_the_serial_table(crane_fmu):
    cases = grid_cases({"boom.length_start": [10.0, 14.0], "luff.angle_start": [0.8, 1.0]})
    serial_info, cluster_info = [], []
    serial = run_sweep(cases, crane_fmu, serial=True, progress=False, lift_duration=LIFT, info=serial_info)
    cluster = run_sweep(cases, crane_fmu, n_workers=2, progress=False, lift_duration=LIFT, info=cluster_info)
    assert _nan_as_none(serial) == _nan_as_none(cluster)
    # one FMU load per worker process, reused (reset) across its cases
    assert len(cluster_info) == 2 and all(i["loads"] <= 1 for i in cluster_info)
    assert sum(i["runs"] for i in cluster_info) == 4
    assert serial_info[0]["loads"] == 1


def test_rated_load_chart_is_monotone_in_radius(crane_fmu):
    """At a fixed boom length the tipping (and rated) load falls as the radius grows."""
    angles = [math.radians(a) for a in (70, 55, 40, 25)]          # radius grows as the boom is lowered
    rows = run_sweep(grid_cases({"boom.length_start": [12.0], "luff.angle_start": angles}), crane_fmu,
                     serial=True, progress=False, lift_duration=0.02)
    radius = [r["radius"] for r in rows]
    tipping = [r["tipping_load"] for r in rows]
    assert np.all(np.diff(radius) > 0)
    assert np.all(np.diff(tipping) < 0), tipping
    r = rows[1]
    assert r["rated_load"] == pytest.approx(0.85 * r["tipping_load"])
    params = {k: r[k] for k in ("boom.length_start", "luff.angle_start")}
    assert r["rated_load"] == stability.rated_load(params)
    assert np.allclose([r[f"S{i}.static"] for i in range(4)], stability.static_support_forces(params))


def test_sweep_verb_writes_table_and_plots(tmp_path, crane_fmu):
    out = tmp_path / "sw"
    assert main(["sweep", "--boom-length", "12", "--luff-deg", "50", "60", "--serial", "--lift-duration", "0.02",
                 "--fmu", str(crane_fmu), "--out", str(out), "--no-progress"]) == 0
    table = read_csv(out / "sweep.csv")
    assert len(table) == 2 and "min_dynamic_support" in table.dtype.names
    for name in ("tipping_load", "rated_load_chart", "min_dynamic_support"):
        assert (out / f"{name}.png").exists()


def test_sweep_grid_error_is_one_line(tmp_path, capsys):
    grid = tmp_path / "g.toml"
    grid.write_text('[grid]\n"boom.length_start" = "long"\n')
    assert main(["sweep", "--grid", str(grid), "--serial"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'grid."boom.length_start" must be a list of numbers' in err


def test_unstable_case_is_flagged_and_the_lift_runs_until_the_load_is_clear(tmp_path, crane_fmu, capsys):
    """Boom 16 m at 30 deg tips under 3 t (statics, independent of the lift); at 70 deg the
    slack-rope lift at 0.25 m/s lifts the load within the 15 s allowed and stops 2 s later."""
    assert stability.tipping_load({"boom.length_start": 16.0, "luff.angle_start": math.radians(30)}) < 3000.0
    assert main(["sweep", "--boom-length", "16", "--luff-deg", "30", "70", "--load-mass", "3000", "--serial",
                 "--out", str(tmp_path), "--fmu", str(crane_fmu), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "STATICALLY UNSTABLE: L 16 m, luff 30 deg" in text
    assert "load never left the ground during the lift: L 16 m, luff 30 deg" in text
    assert "luff 70 deg" not in text
    table = read_csv(tmp_path / "sweep.csv")
    unstable, stable = table[0], table[1]
    assert unstable["statically_stable"] == 0 and math.isnan(unstable["load_clear_at"])
    assert stable["statically_stable"] == 1 and 0.5 < stable["load_clear_at"] < 13.0


def test_the_cluster_starts_quietly_when_another_dask_scheduler_has_port_8787(crane_fmu, capfd):
    import socket
    busy = socket.socket()
    try:
        busy.bind(("", 8787))       # a dask scheduler's default HTTP port, as another one holds it
    except OSError:
        pass                        # held already: the same situation
    busy.listen()
    import warnings
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            cases = grid_cases({"boom.length_start": [10.0]})
            rows = run_sweep(cases, crane_fmu, n_workers=1, progress=False, lift_duration=0.02)
    finally:
        busy.close()
    assert len(rows) == 1
    said = capfd.readouterr().err + "".join(str(w.message) for w in caught)
    assert "8787" not in said, said
