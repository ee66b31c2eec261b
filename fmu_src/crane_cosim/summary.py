"""The figures a crane engineer reads first from a lift: support peaks, margin, dynamic factor."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from truck_crane.parameters import resolve_parameters

__all__ = ["LiftSummary", "summarize"]


@dataclass(frozen=True)
class LiftSummary:
    peak_support_force: float      # N, largest of S0..S3 over the run
    peak_support: str              # which support
    min_stability_margin: float    # 1
    peak_rope_force: float         # N
    static_rope_force: float       # N, rope force at t = 0 (or the hook weight if slack then)
    dynamic_factor: float          # peak / static rope force
    lift_off: bool                 # a support lifted off at some time

    def lines(self) -> list[str]:
        return [f"peak support load      {self.peak_support_force / 1e3:10.2f} kN ({self.peak_support})",
                f"min stability margin   {self.min_stability_margin:10.4f}",
                f"peak dynamic factor    {self.dynamic_factor:10.4f} "
                f"(peak rope force {self.peak_rope_force / 1e3:.2f} kN / static {self.static_rope_force / 1e3:.2f} kN)",
                f"support lift-off       {'yes' if self.lift_off else 'no':>10}"]


def summarize(result: np.ndarray, parameters: dict | None = None) -> LiftSummary:
    """Summary of a result array (from a run or from a result CSV).

    The static rope force is ``rope.force`` at t = 0; when the rope is slack then
    (lift case 3) it is the weight of load and hook from ``parameters``.
    """
    peaks = [float(result[f"S{i}.force"].max()) for i in range(4)]
    i = int(np.argmax(peaks))
    static = float(result["rope.force"][0])
    if static <= 0.0:
        p = resolve_parameters(parameters or {})
        static = (p["load.mass"] + p["load.hook_mass"]) * p["environment.gravity"]
    peak_rope = float(result["rope.force"].max())
    lifted = any(result[f"S{k}.lifted"].max() > 0.5 for k in range(4))
    return LiftSummary(peaks[i], f"S{i}", float(result["stability.margin"].min()), peak_rope, static,
                       peak_rope / static, bool(lifted))
