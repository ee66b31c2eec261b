"""The lift summary: dynamic factor over the static hook load, load clear time, unstable flag."""
import math

import numpy as np

from crane_cosim.summary import summarize
from truck_crane.parameters import resolve_parameters
from truck_crane.signals import OUTPUTS

G = 9.81


def _result(rope, on_ground, supports=(30e3, 30e3, 40e3, 40e3)):
    n = len(rope)
    r = np.zeros(n, dtype=[("time", float)] + [(s.name, float) for s in OUTPUTS])
    r["time"] = np.arange(n) * 0.1
    r["rope.force"] = rope
    r["load.on_ground"] = on_ground
    for i, f in enumerate(supports):
        r[f"S{i}.force"] = f
    r["stability.margin"] = 0.8
    return r


def test_dynamic_factor_is_peak_over_static_hook_load_even_when_the_rope_starts_part_loaded():
    p = resolve_parameters({"load.mass": 3000.0})
    w = (3000.0 + p["load.hook_mass"]) * p["environment.gravity"]
    # lift case 2: the rope starts at 40 % of the weight, the load leaves the ground at t = 0.3 s
    rope = np.array([0.4, 0.6, 0.9, 1.16, 1.05, 1.0]) * w
    s = summarize(_result(rope, [1, 1, 1, 0, 0, 0]), {"load.mass": 3000.0, "load.lift_case": 2}, tipping=False)
    assert math.isclose(s.dynamic_factor, 1.16, rel_tol=1e-12)
    assert math.isclose(s.load_clear_at, 0.3)
    assert not s.statically_unstable


def test_load_never_clear_and_statically_unstable_are_said():
    # boom 16 m at 30 deg tips under 3 t (the sweep's default grid)
    params = {"load.mass": 3000.0, "boom.length_start": 16.0, "luff.angle_start": math.radians(30)}
    s = summarize(_result(np.zeros(4), [1, 1, 1, 1]), params)
    assert s.statically_unstable and s.tipping_load < 3000.0
    text = "\n".join(s.lines())
    assert "never (still on the ground at the end)" in text
    assert "STATICALLY UNSTABLE" in text
