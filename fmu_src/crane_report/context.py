"""Shared run context: output folder, short/full switch, cached simulations, figures."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from truck_crane.api import Scenario, result_dtype, run_scenario  # noqa: E402
from truck_crane.signals import INPUT_INDEX  # noqa: E402
from truck_crane.simulator import CraneSimulator  # noqa: E402


@dataclass
class Section:
    """One report section: its markdown and the key numbers (for validation.json and tests)."""
    key: str
    title: str
    markdown: str
    numbers: dict
    seconds: float = 0.0


@dataclass
class Context:
    out: Path
    short: bool
    log: callable = print
    _runs: dict = field(default_factory=dict)

    @property
    def figures(self) -> Path:
        p = self.out / "figures"
        p.mkdir(parents=True, exist_ok=True)
        return p

    def run(self, key: str, scenario: Scenario) -> np.ndarray:
        """run_scenario, cached by key (several sections share the Table 1 runs)."""
        if key not in self._runs:
            t0 = time.perf_counter()
            self._runs[key] = run_scenario(scenario)
            self.log(f"  ran {key}: {scenario.duration:g} s simulated in {time.perf_counter() - t0:.1f} s")
        return self._runs[key]

    def save(self, fig, name: str) -> str:
        """Save a figure as figures/<name>.png; return the markdown image link."""
        fig.tight_layout()
        fig.savefig(self.figures / f"{name}.png", dpi=110)
        plt.close(fig)
        return f"![{name}](figures/{name}.png)"


def sub_step(parameters: dict) -> float:
    """The RK4 sub-step the simulator uses: min(solver.max_step, linearized stability bound)."""
    sim = CraneSimulator(parameters)
    sim.initialize()
    return float(sim.sub_step)


def run_with_sub_step(scenario: Scenario, h_sub: float) -> np.ndarray:
    """As truck_crane.api.run_scenario, with the RK4 sub-step forced to at most ``h_sub``.

    Used only to refine below the stability bound the simulator picks itself (the
    convergence study); otherwise the report calls run_scenario.
    """
    h = scenario.output_interval
    n = int(round(scenario.duration / h))
    sim = CraneSimulator(scenario.parameters)
    sim.initialize()
    sim.sub_step = min(sim.sub_step, h_sub)
    out = np.empty(n + 1, dtype=result_dtype())
    view = out.view(float).reshape(n + 1, -1)
    u = sim.inputs.copy()
    profiles = [(INPUT_INDEX[k], p if callable(p) else (lambda t, c=float(p): c))
                for k, p in scenario.commands.items()]
    view[0, 0], view[0, 1:] = 0.0, sim.outputs()
    for k in range(n):
        for i, p in profiles:
            u[i] = p(k * h)
        sim.set_inputs(u)
        sim.step(h)
        sim.t = (k + 1) * h
        view[k + 1, 0], view[k + 1, 1:] = (k + 1) * h, sim.outputs()
    return out


def md_table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def g(x, digits: int = 4) -> str:
    """Number with ``digits`` significant digits."""
    if x is None:
        return "-"
    if isinstance(x, float) and not np.isfinite(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}g}"
