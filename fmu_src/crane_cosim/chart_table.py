"""The rated-load chart as crane users read it: a table of radius x boom length.

Each row is a working radius (whole metres), each column a boom length, each cell
the rated load [t] there.  The chart is computed at luffing angles, so its radii are
not whole metres: a cell takes the rated load of the boom's chart point at the
nearest radius at or beyond it, the smaller load (rated load falls with the radius),
never a value interpolated above the curve.  A cell is empty where that boom does
not reach (beyond its largest radius, or closer than its steepest luff); ``*`` marks
loads set by the nominal capacity, which is a cap, not a structural rating.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["rated_table", "write_table", "table_lines", "table_columns"]


def _points(rows, mode, length):
    pts = sorted((r["radius"], r["rated_load"], bool(r["capacity_limited"])) for r in rows
                 if int(r["support.mode"]) == mode and r["boom.length_start"] == length and math.isfinite(r["radius"]))
    return pts


def rated_table(rows, mode: int, step: float = 1.0):
    """(radii [m], boom lengths [m], rated loads [kg] (nan: out of reach), capped flags) of ``mode``."""
    lengths = sorted({r["boom.length_start"] for r in rows if int(r["support.mode"]) == mode})
    per_length = {L: _points(rows, mode, L) for L in lengths}
    reach = [p[0] for pts in per_length.values() for p in pts]
    if not reach:
        return np.array([]), lengths, np.zeros((0, len(lengths))), np.zeros((0, len(lengths)), bool)
    radii = np.arange(math.ceil(min(reach) / step) * step, max(reach) + 1e-9, step)
    loads = np.full((len(radii), len(lengths)), math.nan)
    capped = np.zeros(loads.shape, bool)
    for j, L in enumerate(lengths):
        pts = per_length[L]
        if not pts:
            continue
        for i, R in enumerate(radii):
            if R < pts[0][0] - 1e-9:
                continue                          # closer than the steepest luff reaches
            beyond = [p for p in pts if p[0] >= R - 1e-9]
            if beyond:
                loads[i, j], capped[i, j] = beyond[0][1], beyond[0][2]
    return radii, lengths, loads, capped


def table_columns(lengths) -> dict:
    """name -> (unit, description) of the table CSV's columns."""
    cols = {"support.mode": ("1", "0 outriggers, 1 tyres"), "radius": ("m", "Working radius")}
    for L in lengths:
        cols[f"boom_{L:g}m"] = ("kg", f"Rated load with the boom at {L:g} m (nan: the boom does not reach)")
    return cols


def write_table(rows, path, modes=(0, 1)) -> Path:
    """The table of every mode in ``rows`` as one CSV (with its units file)."""
    from .results_csv import CsvWriter

    modes = [m for m in modes if any(int(r["support.mode"]) == m for r in rows)]
    lengths = sorted({r["boom.length_start"] for r in rows})
    columns = table_columns(lengths)
    with CsvWriter(path, list(columns), columns) as w:
        for mode in modes:
            radii, mode_lengths, loads, _ = rated_table(rows, mode)
            for i, R in enumerate(radii):
                cells = {L: loads[i, j] for j, L in enumerate(mode_lengths)}
                w.write([float(mode), float(R), *[cells.get(L, math.nan) for L in lengths]])
    return Path(path)


def table_lines(rows, mode: int, mode_name: str) -> list[str]:
    """The console table of ``mode``: a heading line, a column line, one line per radius."""
    radii, lengths, loads, capped = rated_table(rows, mode)
    head = (f"  rated load [t] on {mode_name}: at each radius the chart's point at or beyond it "
            "(more --luff-deg: a finer table); * nominal capacity, a cap, not a structural rating")
    out = [head, "  radius [m]" + "".join(f"{f'boom {L:g} m':>11}" for L in lengths)]
    for i, R in enumerate(radii):
        cells = "".join(f"{'-':>10} " if math.isnan(x) else f"{x / 1e3:>10.2f}{'*' if c else ' '}"
                        for x, c in zip(loads[i], capped[i]))
        out.append(f"  {R:>10g}" + cells)
    return out
