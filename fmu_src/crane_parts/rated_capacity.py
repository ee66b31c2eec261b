"""Rated load and chart radius at the crane's configuration, from the rated-load table.

The table (:mod:`crane_parts.rated_load_chart`, generated from the project's chart) holds
the rated load on a grid of support mode, boom length, luffing angle and slew direction.
Between grid points the reciprocal of the rating is interpolated linearly, in luffing
angle, then boom length, then slew direction: the reciprocal rating grows nearly
linearly with the radius, so its chords stay close to it, and on the side of a lower
rating (against the crane's statics, 36 random points between the grid's angles and
lengths in the chart's directions came out at -2.5 % .. +0.1 %; the rating itself
interpolated would be -2.4 % .. +1.8 %). In slew
the node values are the least of each node and its two neighbours: the tipping load
over a slew interval is least at one of its ends (it rises from the edge normals of the
support base, 0, 90 and 180 deg, towards the corners and falls beyond them), so the
interpolation between two such nodes stays below the ratings on the whole interval
(conservative: between the chart's directions by up to 47 % where the rating climbs
steeply towards a support). Outside the grid the nearest edge holds; the slew
angle is folded into 0..180 deg (the carrier is symmetric left to right).

Every operation here is mirrored in ``crane_standalone/crane_controller/crane_controller.c``
in the same order, so that both flavours give the same doubles.
"""
from __future__ import annotations

import math

from . import rated_load_chart as chart

TWO_PI = 2.0 * math.pi
MODES = chart.MODES
#: a rating below this counts as this [kg]: beyond the crane's reach the chart holds 0
RATED_FLOOR = 1.0


def _segment(grid, x):
    """``(i, t)``: ``x`` lies at fraction ``t`` of ``[grid[i], grid[i + 1]]``, clamped to the
    grid's ends (NaN: the first point)."""
    n = len(grid)
    if not x > grid[0]:
        return 0, 0.0
    if not x < grid[n - 1]:
        return n - 2, 1.0
    i = 0
    while x >= grid[i + 1]:
        i += 1
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])


def _lerp(a: float, b: float, t: float) -> float:
    return a + (b - a) * t


def slew_direction(slew_angle: float) -> float:
    """Slew angle folded into [0, pi] (0 over the rear, pi over the front); NaN if not finite."""
    if not math.isfinite(slew_angle):
        return math.nan
    a = math.fmod(abs(slew_angle), TWO_PI)
    return TWO_PI - a if a > math.pi else a


def _node(ratings, j: int) -> float:
    """Reciprocal rating [1/kg] of slew node ``j`` for interpolation: of the least of it and
    its neighbours (mirrored at 0 and 180 deg), at least :data:`RATED_FLOOR`."""
    n = len(ratings)
    before = ratings[j - 1] if j > 0 else ratings[1]
    after = ratings[j + 1] if j < n - 1 else ratings[n - 2]
    return 1.0 / max(min(before, ratings[j], after), RATED_FLOOR)


def reciprocal_rating(mode: int, boom_length: float, luff_angle: float, slew_angle: float) -> float:
    """1 / rated load [1/kg] at this configuration: the utilization per kg of load."""
    table = chart.RATED[mode]
    i, tl = _segment(chart.LENGTHS, boom_length)
    k, ta = _segment(chart.ANGLES, luff_angle)
    j, ts = _segment(chart.SLEWS, slew_direction(slew_angle))

    def at_node(jj):
        short = _lerp(_node(table[i][k], jj), _node(table[i][k + 1], jj), ta)
        long = _lerp(_node(table[i + 1][k], jj), _node(table[i + 1][k + 1], jj), ta)
        return _lerp(short, long, tl)

    return _lerp(at_node(j), at_node(j + 1), ts)


def rated_load(mode: int, boom_length: float, luff_angle: float, slew_angle: float) -> float:
    """Rated load [kg] (load mass, the hook block extra) at this configuration, at least
    :data:`RATED_FLOOR`."""
    return 1.0 / reciprocal_rating(mode, boom_length, luff_angle, slew_angle)


def chart_radius(mode: int, boom_length: float, luff_angle: float) -> float:
    """The chart's working radius [m] at this boom length and luffing angle (the rated
    load hanging, boom in the least stable direction)."""
    table = chart.RADIUS[mode]
    i, tl = _segment(chart.LENGTHS, boom_length)
    k, ta = _segment(chart.ANGLES, luff_angle)
    return _lerp(_lerp(table[i][k], table[i][k + 1], ta), _lerp(table[i + 1][k], table[i + 1][k + 1], ta), tl)
