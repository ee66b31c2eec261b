"""The sweep's plots: tipping and rated load against radius per boom length, and the
smallest support load of each case's dynamic lift; titled with the grid they show."""
from __future__ import annotations

import math

import numpy as np

from .plots import _legend_below, plt, title

__all__ = ["GRID_LABELS", "grid_text", "sweep_figures"]

#: axes of a sweep grid as the titles name them: parameter -> (label, scale, unit)
GRID_LABELS = {"boom.length_start": ("boom", 1.0, "m"), "luff.angle_start": ("luff", 180 / math.pi, "deg"),
               "slew.angle_start": ("slew", 180 / math.pi, "deg"), "load.mass": ("load", 1e-3, "t"),
               "ground.stiffness": ("ground stiffness", 1e-6, "MN/m")}


def grid_text(table: np.ndarray) -> str:
    """The grid of a sweep table in words: ``boom 12, 16 m x luff 30, 50 deg (load 3 t, outriggers)``."""
    from truck_crane.parameters import PARAMETERS

    axes, fixed = [], []
    for n in table.dtype.names:
        if n not in PARAMETERS:
            continue
        label, scale, unit = GRID_LABELS.get(n, (n, 1.0, PARAMETERS[n].unit))
        values = np.unique(table[n])
        text = f"{label} {', '.join(f'{v * scale:.4g}' for v in values)}" + (f" {unit}" if unit != "1" else "")
        (axes if len(values) > 1 else fixed).append(text if n != "support.mode" else
                                                    ("tyres" if values[0] == 1 else "outriggers"))
    if "load.mass" not in table.dtype.names:
        fixed.append(f"load {PARAMETERS['load.mass'].value / 1e3:g} t")
    if "support.mode" not in table.dtype.names:
        fixed.append("outriggers")
    return " x ".join(axes) + (f" ({', '.join(fixed)})" if fixed else "")


def sweep_figures(table: np.ndarray, name: str = "sweep") -> list[tuple[str, object]]:
    """(file name, figure) of the sweep plots: tipping and rated load against radius per
    boom length, and the smallest support load of the dynamic lift.

    Statically unstable cases (``statically_stable`` 0: the load above its tipping
    load) are red crosses on the tipping-load and dynamic plots; the rated load is the
    crane's, whatever the load, so its plot has none.  Titles name the grid.
    """
    from truck_crane.stability import RATED_FRACTION

    names = table.dtype.names
    lengths = np.unique(table["boom.length_start"]) if "boom.length_start" in names else [None]
    # tipping and rated load do not depend on the load mass: one curve per boom length,
    # at the first value of every other grid axis
    other = [n for n in ("slew.angle_start", "ground.stiffness", "load.mass") if n in names]
    ref = np.ones(len(table), bool)
    for n in other:
        ref &= table[n] == table[n][0]
    mode = int(table["support.mode"][0]) if "support.mode" in names else 0
    unstable = table["statically_stable"] == 0 if "statically_stable" in names else np.zeros(len(table), bool)
    grid = grid_text(table)
    figures = []

    def per_length(column, ylabel, what, stem, scale=1e-3, zero_line=False, crosses=True):
        fig, ax = plt.subplots(figsize=(9, 5), layout="constrained")
        for L in lengths:
            sel = ref & ((table["boom.length_start"] == L) if L is not None else True)
            rows = table[sel]
            order = np.argsort(rows["radius"])
            ax.plot(rows["radius"][order], rows[column][order] * scale, "o-", ms=4,
                    label=f"boom {L:g} m" if L is not None else None)
        bad = table[unstable & ref]
        if crosses and len(bad):
            ax.plot(bad["radius"], np.nan_to_num(bad[column]) * scale, "x", color="red", ms=11, mew=2.5, ls="none",
                    label=f"statically unstable ({len(bad)} case{'s' if len(bad) > 1 else ''}: load > tipping load; "
                          "drawn at the unloaded hook radius)")
        if zero_line:
            ax.axhline(0.0, color="red", lw=1.0, label="0: a support lifts off")
        ax.set_xlabel("working radius [m]")
        ax.set_ylabel(ylabel)
        ax.set_title(title(what, name) + "\n" + grid, fontsize=11)
        ax.grid(True, alpha=0.3)
        _legend_below(fig, [ax])
        figures.append((stem, fig))

    per_length("tipping_load", "static tipping load [t]", "Static tipping load", "tipping_load.png")
    per_length("rated_load", "rated load [t]",
               f"Rated load, {100 * RATED_FRACTION[mode]:.0f} % of the tipping load "
               f"({'tyres' if mode else 'outriggers'})", "rated_load_chart.png", crosses=False)
    per_length("min_dynamic_support", "smallest support load [kN]",
               "Smallest support load during the slack-rope lift", "min_dynamic_support.png", zero_line=True)
    return figures
