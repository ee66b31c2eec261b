"""PNG plots of a scenario result and of a sweep table (matplotlib, Agg backend)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["RESULT_PLOTS", "plot_result", "plot_sweep"]

RESULT_PLOTS = ("support_loads", "boom_deflection", "load_sway", "rope_force", "stability_margin")


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _axes(title, ylabel):
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.set_title(title)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def plot_result(result: np.ndarray, out_dir, title: str = "") -> list[Path]:
    """Support loads, boom deflection, load sway, rope force and stability margin.

    Returns the paths of the PNG files written to ``out_dir``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = result["time"]
    prefix = f"{title}: " if title else ""
    paths = []

    fig, ax = _axes(prefix + "support loads", "force [kN]")
    for i, where in enumerate(("front left", "front right", "rear left", "rear right")):
        ax.plot(t, result[f"S{i}.force"] / 1e3, label=f"S{i} ({where})")
    ax.axhline(0.0, color="red", ls="--", lw=1, label="lift-off")
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "support_loads.png"))

    fig, ax = _axes(prefix + "boom tip deflection", "deflection [mm]")
    ax.plot(t, result["boom.deflection_vertical"] * 1e3, label="vertical (q8 L)")
    ax.plot(t, result["boom.deflection_horizontal"] * 1e3, label="horizontal (q7 L)")
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "boom_deflection.png"))

    fig, ax = _axes(prefix + "load sway", "angle [deg]")
    ax.plot(t, np.degrees(result["q[9]"]), label="q9 (boom plane)")
    ax.plot(t, np.degrees(result["q[10]"]), label="q10 (normal to it)")
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "load_sway.png"))

    fig, ax = _axes(prefix + "rope force", "force [kN]")
    ax.plot(t, result["rope.force"] / 1e3)
    paths.append(_save(fig, out / "rope_force.png"))

    fig, ax = _axes(prefix + "stability margin", "margin [1]")
    ax.plot(t, result["stability.margin"])
    ax.axhline(0.0, color="red", ls="--", lw=1, label="lift-off")
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "stability_margin.png"))
    return paths


def plot_sweep(table: np.ndarray, out_dir) -> list[Path]:
    """Tipping load and rated load against radius per boom length; minimum dynamic support load."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    names = table.dtype.names
    lengths = np.unique(table["boom.length_start"]) if "boom.length_start" in names else [None]
    # tipping and rated load do not depend on the load mass: one curve per boom length,
    # at the first value of every other grid axis
    other = [n for n in ("slew.angle_start", "ground.stiffness", "load.mass") if n in names]
    ref = np.ones(len(table), bool)
    for n in other:
        ref &= table[n] == table[n][0]

    def per_length(column, ylabel, title, name, scale=1e-3, subset=ref):
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for L in lengths:
            rows = table[subset & ((table["boom.length_start"] == L) if L is not None else True)]
            order = np.argsort(rows["radius"])
            ax.plot(rows["radius"][order], rows[column][order] * scale, "o-", ms=3,
                    label=f"L = {L:g} m" if L is not None else None)
        ax.set_xlabel("working radius [m]")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        if lengths[0] is not None:
            ax.legend(fontsize=8)
        paths.append(_save(fig, out / name))

    per_length("tipping_load", "tipping load [t]", "Static tipping load", "tipping_load.png")
    per_length("rated_load", "rated load [t]", "Rated load chart (85 % outriggers / 75 % tyres of tipping)",
               "rated_load_chart.png")
    per_length("min_dynamic_support", "min support load [kN]",
               "Minimum support load during the slack-rope lift (case 3, 0.25 m/s)", "min_dynamic_support.png")
    return paths
