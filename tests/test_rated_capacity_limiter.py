"""The rated capacity limiter on the crane, against the project's rated-load chart.

Known answers: the chart (crane_cosim.chart, computed here from the crane's statics,
not read from the limiter's table) gives the rated load over the working radius. The
crane and the controller are coupled in Python as the SSP master couples their FMUs
(tests/rcl_cosim.py); the load is the chart's rated load at one of its points, the boom
luffs down through it gently (0.005 rad/s), and where the limiter cuts off and warns the
load must be 100 % and 90 % of the chart's rated load at the radius the load hangs at,
within 3 %.
"""
import math

import numpy as np
import pytest

from crane_cosim import chart
from crane_parts import rated_capacity
from crane_parts.crane_controller import CraneControllerParameters
from rcl_cosim import first, lifted, profiles, run

LENGTH = 13.0                      # between the table's lengths, one of the chart's own
ANGLES = (35.0, 45.0, 55.0)        # deg: three radii, 10 m, 8.7 m and 7.0 m
TOLERANCE = 0.03
RATE = 0.005                       # rad/s, the luff reference ramp
ROPE = 3.0


@pytest.fixture(scope="module")
def rows():
    """The chart on the test's boom length, 30..65 deg, both support modes."""
    return chart.chart_rows(lengths=(LENGTH,), angles=tuple(range(30, 66, 5)), workers=1)


def chart_rated(rows, mode, radius):
    """Rated load [kg] of the chart at ``radius``, read between its points."""
    points = sorted((r["radius"], r["rated_load"]) for r in rows if r["support.mode"] == mode)
    radii, rated = zip(*points)
    return float(np.interp(radius, radii, rated))


def luff_down(mode, mass, slew, start, target, stop=None, other_profiles=None, crane=None, **limiter):
    """The boom luffed from ``start`` to ``target`` [rad] along a reference ramp of RATE
    (P control, 0.5 1/s, at most 0.02 rad/s), until ``stop`` (5 s after the ramp)."""
    t2 = 1.0 + (start - target) / RATE
    parameters = CraneControllerParameters(
        profiles=profiles(**(other_profiles or {}),
                          luff=((1.0, t2, t2 + 100.0, t2 + 101.0), (start, target, target, target))),
        luff_output_mode=2, luff_kp=0.5, luff_ki=0.0, luff_max_speed=0.02, limiter_support_mode=mode, **limiter)
    return run({"load.mass": mass, "luff.angle_start": start, "hoist.rope_length_start": ROPE,
                "slew.angle_start": slew, "support.mode": mode, "boom.length_start": LENGTH, **(crane or {})},
               parameters, t2 + 5.0 if stop is None else stop)


def radius(rec, k):
    """Working radius [m] of the load at point k (slewing axis at x = 0)."""
    return float(math.hypot(rec["load.x"][k], rec["load.y"][k]))


@pytest.mark.parametrize("mode", [0, 1])
@pytest.mark.parametrize("angle", ANGLES)
def test_cutoff_and_warning_at_the_charts_rated_load(rows, mode, angle):
    row = next(r for r in rows if r["support.mode"] == mode and r["luff_deg"] == angle)
    mass, slew = row["rated_load"], math.radians(row["governing_slew_deg"])   # the least stable direction
    rec = luff_down(mode, mass, slew, math.radians(angle + 12.0), math.radians(angle - 8.0),
                    limiter_stability_guard=False)
    cut, warn = first(rec, "cutoff"), first(rec, "warning")
    assert warn is not None and cut is not None and warn < cut
    at_cut = mass / chart_rated(rows, mode, radius(rec, cut))
    at_warning = mass / chart_rated(rows, mode, radius(rec, warn))
    print(f"\nmode {mode}, {angle:g} deg, {mass:.0f} kg: cut-off at r = {radius(rec, cut):.3f} m (chart "
          f"{row['radius']:.3f} m), load {at_cut:.4f} of the chart; warning at r = {radius(rec, warn):.3f} m, "
          f"{at_warning:.4f}; the boom stopped at {math.degrees(rec['q[12]'][-1]):.2f} deg "
          f"(chart point {angle:g} deg); lifted {lifted(rec)}")
    assert at_cut == pytest.approx(1.0, rel=TOLERANCE)
    assert at_warning == pytest.approx(0.9, rel=TOLERANCE)
    if mode == 0:       # over the rear all four outriggers stay down (on tyres over the side one
        assert lifted(rec) == []    # wheel lifts at the chart's rated load: its rule rates tipping)
    # the luff stops: the boom ends within the chart point's 5 deg neighbourhood
    assert abs(math.degrees(rec["q[12]"][-1]) - angle) < 5.0
    assert rec["utilization"].max() < 1.0 + TOLERANCE


def _during(rec, t0, t1):
    return (rec["time"] >= t0) & (rec["time"] < t1)


def test_after_a_cutoff_only_the_moment_reducing_motions_move(rows):
    # on outriggers over the rear, cut off by luffing down; then the operator asks for
    # hoist up (20-22 s) and down (from 22 s), slews away from the rear (20-23 s),
    # telescopes out (24-26 s) and in (from 26 s)
    row = next(r for r in rows if r["support.mode"] == 0 and r["luff_deg"] == 45.0)
    others = {"hoist": ((20.0, 20.0, 22.0, 22.0), (0.0, 0.05, 0.05, -0.05)),
              "slew": ((20.0, 20.0, 23.0, 23.0), (0.0, 0.02, 0.02, 0.0)),
              "telescope": ((24.0, 24.0, 26.0, 26.0), (0.0, 0.05, 0.05, -0.05))}
    rec = luff_down(0, row["rated_load"], 0.0, math.radians(49.0), math.radians(37.0), stop=34.0,
                    other_profiles=others, limiter_stability_guard=False)
    cut = first(rec, "cutoff")
    assert rec["time"][cut] < 20.0 and rec["cutoff"][_during(rec, rec["time"][cut], 26.0)].all()
    up, down = _during(rec, 20.5, 22.0), _during(rec, 22.5, 24.0)
    assert (rec["hoist_speed"][up] == 0.0).all() and np.ptp(rec["q[13]"][up]) < 1e-3       # hoist up: blocked
    assert (rec["hoist_speed"][down] == -0.05).all() and np.diff(rec["q[13]"][down]).min() > 0  # down: free
    slewing = _during(rec, 20.5, 23.0)
    assert rec["slew_speed"][slewing] == pytest.approx(0.02) and np.diff(rec["q[11]"][slewing]).min() > 0
    out, back = _during(rec, 24.5, 26.0), _during(rec, 26.5, 34.0)
    assert (rec["telescope_speed"][out] == 0.0).all() and np.ptp(rec["q[15]"][out]) < 1e-3  # out: blocked
    assert (rec["telescope_speed"][back] == -0.05).all() and np.diff(rec["q[15]"][back]).max() < 0
    # telescoping in lowers the utilization: the cut-off releases below 1 - hysteresis
    released = first({"r": ~(rec["cutoff"] > 0.5) & (rec["time"] > 26.0)}, "r")
    assert released is not None
    assert rec["utilization"][released] < 1.0 - 0.05 + 1e-9
    assert lifted(rec) == []


def test_slewing_into_a_lower_rated_zone_stops_and_slewing_back_is_free():
    from truck_crane import stability
    # on outriggers the rear rates least: a load between the ratings over the rear and over
    # the side, slewed from the side towards the rear, then back (from 60 s)
    angle = math.radians(45.0)
    side, rear = (rated_capacity.rated_load(0, LENGTH, angle, s) for s in (math.pi / 2, 0.0))
    mass = 0.5 * (side + rear)
    slew = {"slew": ((1.0, 2.0, 60.0, 61.0), (0.0, -0.03, -0.03, 0.03))}
    rec = luff_down(0, mass, math.pi / 2, angle, angle, stop=70.0, other_profiles=slew, limiter_stability_guard=False)
    cut = first(rec, "cutoff")
    assert cut is not None and rec["time"][cut] < 55.0
    held = _during(rec, rec["time"][cut] + 3.0, 60.0)
    stop = float(rec["q[11]"][held].mean())
    assert np.ptp(rec["q[11]"][held]) < 1e-3 and 0.0 < stop < math.pi / 2      # stopped between side and rear
    assert (rec["slew_speed"][held] == 0.0).all()
    # the crane's own rating in that direction (its statics, not the limiter's table) holds the load
    tipping = stability.tipping_load({"support.mode": 0, "boom.length_start": LENGTH, "luff.angle_start": angle,
                                      "slew.angle_start": stop})
    own = min(chart.DEFAULT_PERCENT[0] / 100.0 * tipping, chart.NOMINAL_CAPACITY)
    print(f"\n{mass:.0f} kg (rear {rear:.0f}, side {side:.0f}): slew stopped at {math.degrees(stop):.1f} deg, "
          f"the crane's rating there {own:.0f} kg; lifted {lifted(rec)}")
    assert mass <= own * (1.0 + TOLERANCE)
    back = _during(rec, 61.5, 70.0)
    assert rec["slew_speed"][back] == pytest.approx(0.03) and np.diff(rec["q[11]"][back]).min() > 0
    # (a front support lifts there, as the chart lets it: its rule rates the tipping of two
    # supports of one side, and between its directions the crane stands on three before
    # that; the stability guard, off here, is the limiter for that)


#: ssp/load_limiter: 9.1 t on 12 m, the boom 0.12 rad (7 deg) off the rear, luffed down
#: gently from 1.2 to 1.025 rad (u = 1.13 of the limiter's rating at the end)
PACKAGE = dict(mode=0, mass=9100.0, slew=0.12, start=1.2, target=1.025, crane={"boom.length_start": 12.0},
               limiter_threshold_fraction=0.01, limiter_dynamic_allowance=0.01)


def test_limiter_off_lifts_a_support_where_the_limiter_does_not():
    on = luff_down(**PACKAGE)
    off = luff_down(**PACKAGE, limiter_enabled=False)
    print(f"\non: cut-off at {on['time'][first(on, 'cutoff')]:.2f} s, boom stopped at {on['q[12]'][-1]:.4f} rad, "
          f"least support margin {on['stability.margin'][10:].min():.3f}, lifted {lifted(on)}; "
          f"off: boom at {off['q[12]'][-1]:.4f} rad, utilization {off['utilization'][-1]:.3f}, lifted {lifted(off)} "
          f"from {off['time'][min(first(off, f'S{i}.lifted') for i in lifted(off))]:.2f} s")
    assert lifted(on) == [] and on["stability.margin"][10:].min() > 0.0
    assert on["cutoff"].any() and on["q[12]"][-1] > PACKAGE["target"] + 0.03
    assert lifted(off) != [] and off["q[12]"][-1] == pytest.approx(PACKAGE["target"], abs=1e-3)
