"""The figures a crane engineer reads first from a lift.

* peak and smallest support load (S0..S3) and the smallest stability margin
  (``stability.margin``: smallest support load over a quarter of the weight the
  supports carry;
  1 evenly loaded, 0 a support lifting off);
* the dynamic factor: peak rope force over the static hook load (load and hook
  block weight), always, whatever the lift case (EN 13001-2's phi2 is defined so);
* when the load left the ground (``load.on_ground`` turning false), or that it never did;
* static stability: the tipping load of the configuration against the load mass
  (:func:`truck_crane.stability.tipping_load`); a load above it is flagged
  ``STATICALLY UNSTABLE``;
* the peak ground bearing pressure under a pad, when the result has it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from truck_crane.parameters import resolve_parameters

__all__ = ["LiftSummary", "summarize", "static_hook_load", "lift_off_time"]


@dataclass(frozen=True)
class LiftSummary:
    peak_support_force: float      # N, largest of S0..S3 over the run
    peak_support: str              # which support
    min_support_force: float       # N, smallest of S0..S3 over the run
    min_stability_margin: float    # 1
    peak_rope_force: float         # N
    static_hook_load: float        # N, (load.mass + load.hook_mass) g
    dynamic_factor: float          # peak rope force / static hook load
    lift_off: bool                 # a support lifted off at some time
    load_clear_at: float           # s, first time the load is off the ground (nan: never; 0: hung from the start)
    load_mass: float               # kg
    tipping_load: float            # kg, static tipping load (nan: not computed)
    peak_pad_pressure: float = math.nan   # Pa (nan: not in the result)
    peak_pad: str = ""
    allowable_pressure: float = math.nan   # Pa, ground.allowable_pressure

    @property
    def statically_unstable(self) -> bool:
        return math.isfinite(self.tipping_load) and self.load_mass > self.tipping_load

    def lines(self) -> list[str]:
        if self.load_clear_at == 0.0:
            clear = "hanging from t = 0"
        elif math.isnan(self.load_clear_at):
            clear = "never (still on the ground at the end)"
        else:
            clear = f"at t = {self.load_clear_at:.2f} s"
        out = [f"peak support load      {self.peak_support_force / 1e3:10.2f} kN ({self.peak_support})",
               f"min support load       {self.min_support_force / 1e3:10.2f} kN",
               f"min stability margin   {self.min_stability_margin:10.4f}  (min support load / quarter of "
               f"the weight on the supports; 0 = lift-off)",
               f"dynamic factor         {self.dynamic_factor:10.4f}  (peak rope force "
               f"{self.peak_rope_force / 1e3:.2f} kN / static hook load {self.static_hook_load / 1e3:.2f} kN)",
               f"load clear of ground   {clear}",
               f"support lift-off       {'yes' if self.lift_off else 'no':>10}"]
        if math.isfinite(self.peak_pad_pressure):
            over = self.peak_pad_pressure > self.allowable_pressure
            out.append(f"peak ground pressure   {self.peak_pad_pressure / 1e3:10.1f} kPa ({self.peak_pad}; allowable "
                       f"{self.allowable_pressure / 1e3:g} kPa{': EXCEEDED' if over else ''})")
        if math.isfinite(self.tipping_load):
            share = 100 * self.load_mass / self.tipping_load if self.tipping_load > 0 else math.inf
            verdict = ("STATICALLY UNSTABLE: the load exceeds the tipping load" if self.statically_unstable
                       else "statically stable")
            out.append(f"static tipping load    {self.tipping_load / 1e3:10.3f} t  (load {self.load_mass / 1e3:g} t "
                       f"= {share:.0f} %: {verdict})")
        return out


def static_hook_load(parameters: dict | None) -> float:
    """(load.mass + load.hook_mass) * g [N] of the (resolved) parameters."""
    p = resolve_parameters(parameters or {})
    return (p["load.mass"] + p["load.hook_mass"]) * p["environment.gravity"]


def lift_off_time(result: np.ndarray) -> float:
    """First output time at which ``load.on_ground`` is false (0 if never on it; nan if always)."""
    on = result["load.on_ground"] > 0.5
    off = np.flatnonzero(~on)
    return math.nan if len(off) == 0 else float(result["time"][off[0]])


def summarize(result: np.ndarray, parameters: dict | None = None, tipping: bool = True) -> LiftSummary:
    """Summary of a result array (from a run or from a result CSV).

    ``tipping`` computes the static tipping load of the configuration (about 0.2 s).
    """
    from truck_crane import stability

    peaks = [float(result[f"S{i}.force"].max()) for i in range(4)]
    i = int(np.argmax(peaks))
    w = static_hook_load(parameters)
    peak_rope = float(result["rope.force"].max())
    lifted = any(result[f"S{k}.lifted"].max() > 0.5 for k in range(4))
    p = resolve_parameters(parameters or {})
    tip = stability.tipping_load(parameters or {}) if tipping else math.nan
    pad, pad_name = math.nan, ""
    if "S0.pressure" in result.dtype.names:
        pads = [float(result[f"S{k}.pressure"].max()) for k in range(4)]
        j = int(np.argmax(pads))
        pad, pad_name = pads[j], f"S{j}"
    return LiftSummary(peaks[i], f"S{i}", float(min(result[f"S{k}.force"].min() for k in range(4))),
                       float(result["stability.margin"].min()), peak_rope, w, peak_rope / w, bool(lifted),
                       lift_off_time(result), float(p["load.mass"]), float(tip), pad, pad_name,
                       float(p["ground.allowable_pressure"]))
