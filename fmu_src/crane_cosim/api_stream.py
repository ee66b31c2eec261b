"""``truck_crane.api.run_scenario`` with each output row handed out as it is computed.

The loop is the API's own (same simulator calls in the same order, exact time grid),
so the results are identical; a test checks that against ``run_scenario``.  Streaming
lets ``truck-crane run`` write its CSV incrementally (a valid truncated file on Ctrl-C).
"""
from __future__ import annotations

import math

import numpy as np

from truck_crane.api import result_dtype
from truck_crane.signals import INPUT_INDEX
from truck_crane.simulator import CraneSimulator

__all__ = ["stream_scenario"]


def stream_scenario(scenario, on_row=None, progress=None, backend: str = "auto") -> np.ndarray:
    """Simulate ``scenario`` like :func:`truck_crane.api.run_scenario`.

    Parameters
    ----------
    on_row : callable, optional
        Called with each row (a float array: time, then the OUTPUTS) once computed.
    progress : tqdm-like, optional
        ``update(1)`` per step.
    """
    for name in scenario.commands:
        if name not in INPUT_INDEX:
            raise ValueError(f"command {name!r} is not an input; inputs: {sorted(INPUT_INDEX)}")
    h = float(scenario.output_interval)
    n = int(round(scenario.duration / h))
    if not (h > 0 and n >= 1 and math.isclose(n * h, scenario.duration, rel_tol=1e-9, abs_tol=1e-12)):
        raise ValueError(f"duration {scenario.duration} is not a positive multiple of "
                         f"output_interval {scenario.output_interval}")
    sim = CraneSimulator(scenario.parameters, backend=backend)
    sim.initialize(0.0)
    profiles = [(INPUT_INDEX[k], p if callable(p) else (lambda t, c=float(p): c))
                for k, p in scenario.commands.items()]
    out = np.empty(n + 1, dtype=result_dtype())
    view = out.view(float).reshape(n + 1, -1)
    u = sim.inputs.copy()

    def apply(t):
        for i, prof in profiles:
            u[i] = prof(t)
        sim.set_inputs(u)

    apply(0.0)
    view[0, 0], view[0, 1:] = 0.0, sim.outputs()
    if on_row is not None:
        on_row(view[0])
    for k in range(n):
        apply(k * h)
        sim.step(h)
        sim.t = (k + 1) * h
        view[k + 1, 0], view[k + 1, 1:] = (k + 1) * h, sim.outputs()
        if on_row is not None:
            on_row(view[k + 1])
        if progress is not None:
            progress.update(1)
    return out
