"""Run a scenario: parameters, drive command profiles, duration, output interval.

>>> from truck_crane import api, scenarios
>>> result = api.run_scenario(scenarios.table1_case(1))
>>> result["S0.force"].min()          # doctest: +SKIP
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .signals import INPUT_INDEX, OUTPUTS
from .simulator import CraneSimulator

__all__ = ["Profile", "Scenario", "run_scenario", "result_dtype"]


@dataclass(frozen=True)
class Profile:
    """Piecewise-linear command profile through (times[i], values[i]); held beyond."""

    times: tuple
    values: tuple

    def __post_init__(self):
        t = np.asarray(self.times, dtype=float)
        if t.ndim != 1 or len(t) != len(self.values) or len(t) == 0:
            raise ValueError("a profile needs equally many times and values (at least one)")
        if np.any(np.diff(t) < 0):
            raise ValueError(f"profile times must not decrease: {list(self.times)}")

    def __call__(self, t: float) -> float:
        return float(np.interp(t, self.times, self.values))

    @classmethod
    def pulse(cls, start: float, stop: float, value: float, ramp: float = 0.02) -> "Profile":
        """0 before ``start``, ``value`` from start+ramp to stop, 0 after stop+ramp."""
        return cls((0.0, start, start + ramp, stop, stop + ramp), (0.0, 0.0, value, value, 0.0))


@dataclass
class Scenario:
    """A simulation case.

    Parameters
    ----------
    name : str
    parameters : dict
        Overrides of the AD-16 parameter set (validated when run).
    commands : dict
        Input name (``truck_crane.signals.INPUTS``) -> :class:`Profile` or constant.
    duration : float
        Simulated time [s].
    output_interval : float
        Communication / output interval [s]; commands are sampled at its start.
    """

    name: str
    parameters: dict = field(default_factory=dict)
    commands: dict = field(default_factory=dict)
    duration: float = 10.0
    output_interval: float = 0.01
    description: str = ""


def result_dtype() -> np.dtype:
    return np.dtype([("time", float)] + [(s.name, float) for s in OUTPUTS])


def run_scenario(scenario: Scenario, backend: str = "auto", progress=None, on_row=None) -> np.ndarray:
    """Simulate ``scenario`` and return the time series of every output.

    Parameters
    ----------
    progress : callable, optional
        ``progress(total=n)`` returning a tqdm-like bar (``update``, ``close``).
    on_row : callable, optional
        Called with each row (time, then the outputs) as soon as it is computed, so
        a caller can write results incrementally.

    Returns
    -------
    numpy structured array, shape (n+1,)
        Field ``time`` and one field per output of ``truck_crane.signals.OUTPUTS``
        (Booleans as 0.0/1.0), at t_k = k * output_interval, k = 0..n.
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
    view[0, 0], view[0, 1:] = 0.0, sim.outputs(copy=False)
    if on_row is not None:
        on_row(view[0])
    bar = progress(total=n) if progress else None
    for k in range(n):
        t = k * h
        apply(t)
        sim.step(h)
        sim.t = (k + 1) * h          # exact grid t_k = k h
        view[k + 1, 0], view[k + 1, 1:] = (k + 1) * h, sim.outputs(copy=False)   # copied into the row
        if on_row is not None:
            on_row(view[k + 1])
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return out
