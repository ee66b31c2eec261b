"""Rated-load chart: rated capacity over working radius for each boom length, on
outriggers and on tyres (``truck-crane chart``).

For every boom length and luffing angle, and for each support mode:

1. the static tipping load (:func:`truck_crane.stability.tipping_load`: the largest
   hook load for which the static equilibrium with unilateral supports and all elastic
   deformations exists without two supports of one side lifted) with the boom over
   the rear, over the side and over the front (slew 0, 90 and 180 deg; the carrier is
   symmetric left to right); the smallest of them governs (a 360 deg chart);
2. rated load = the stability percentage of that tipping load, capped at the crane's
   nominal capacity; percentages by default those of ASME B30.5 (para. 5-1.1.1, taken
   from SAE J765) for truck cranes: 85 % on fully extended outriggers, 75 % on tyres.
   Other rules (e.g. 75 % / 66.7 %) are options;
3. the working radius is that of the rated load hanging (boom deflected under it).

Only stability limits the chart: the strength of boom, rope and hydraulics is not in
the model, so a real chart's structural limits at short radius are not shown except
through the nominal capacity.
"""
from __future__ import annotations

import math
import os
import textwrap
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from . import chart_table
from .progress import progress

__all__ = ["RULE_SOURCE", "chart_rows", "write_chart", "chart_figure", "plot_chart", "add_arguments", "main_chart"]

RULE_SOURCE = "ASME B30.5 para. 5-1.1.1 (SAE J765): 85 % on outriggers fully extended, 75 % on tyres"
DEFAULT_PERCENT = {0: 85.0, 1: 75.0}
MODES = {0: "outriggers", 1: "tyres"}
SLEWS_DEG = (0.0, 90.0, 180.0)
DEFAULT_LENGTHS = (8.0, 13.0, 18.0)
DEFAULT_ANGLES = (15.0, 25.0, 35.0, 45.0, 55.0, 65.0, 75.0)
NOMINAL_CAPACITY = 16000.0      # kg, AD-16: 16 t class
COLUMNS = {  # name -> (unit, description): the chart CSV and its units sidecar
    "support.mode": ("1", "0 outriggers, 1 tyres"),
    "boom.length_start": ("m", "Boom length"),
    "luff_deg": ("deg", "Luffing angle"),
    "radius": ("m", "Working radius with the rated load hanging"),
    "tipping_load": ("kg", "Smallest static tipping load over the slew directions"),
    "governing_slew_deg": ("deg", "Slew angle of that smallest tipping load (0 over the rear)"),
    "stability_percent": ("%", "Share of the tipping load allowed"),
    "rated_load": ("kg", "Rated load: stability_percent of tipping_load, at most the nominal capacity"),
    "capacity_limited": ("1", "1 if the nominal capacity, not stability, sets the rated load"),
}


def _case(args):
    mode, length, angle_deg, percent, capacity, extra = args
    from truck_crane import stability
    from truck_crane.statics import EquilibriumError

    base = dict(extra, **{"support.mode": mode, "boom.length_start": length,
                          "luff.angle_start": math.radians(angle_deg)})
    tips = [(stability.tipping_load(dict(base, **{"slew.angle_start": math.radians(s)})), s) for s in SLEWS_DEG]
    tipping, slew = min(tips)
    by_stability = percent / 100.0 * tipping
    rated = min(by_stability, capacity)
    try:
        radius = stability.working_radius(dict(base, **{"slew.angle_start": math.radians(slew),
                                                        "load.mass": rated}))
    except EquilibriumError:
        radius = math.nan
    return {"support.mode": mode, "boom.length_start": length, "luff_deg": angle_deg, "radius": radius,
            "tipping_load": tipping, "governing_slew_deg": slew, "stability_percent": percent,
            "rated_load": rated, "capacity_limited": float(by_stability > capacity)}


def chart_rows(lengths=DEFAULT_LENGTHS, angles=DEFAULT_ANGLES, percent=None, capacity=NOMINAL_CAPACITY,
               modes=(0, 1), parameters=None, workers=None, bar=None) -> list[dict]:
    """One row per (mode, boom length, luffing angle), in that order; ``bar`` (tqdm-like,
    e.g. :func:`crane_cosim.progress.progress`) counts the points done."""
    from truck_crane.parameters import resolve_parameters

    percent = {**DEFAULT_PERCENT, **(percent or {})}
    extra = dict(parameters or {})
    resolve_parameters(extra)                     # one-line ParameterError before the pool starts
    jobs = [(m, float(L), float(a), percent[m], capacity, extra) for m in modes for L in lengths for a in angles]
    workers = workers or min(os.cpu_count() or 1, len(jobs))
    rows = []
    if workers <= 1:
        results = map(_case, jobs)
        pool = None
    else:
        pool = ProcessPoolExecutor(max_workers=workers)
        results = pool.map(_case, jobs)
    try:
        for row in results:
            rows.append(row)
            if bar is not None:
                bar.update(1)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return rows


def write_chart(rows, path) -> Path:
    from .results_csv import CsvWriter

    names = list(COLUMNS)
    with CsvWriter(path, names, COLUMNS) as w:
        for r in rows:
            w.write([r[n] for n in names])
    return Path(path)


def rule_text(rows) -> str:
    percents = {int(r["support.mode"]): r["stability_percent"] for r in rows}
    parts = [f"{percents[m]:g} % of the static tipping load on {MODES[m]}" for m in sorted(percents)]
    default = all(percents[m] == DEFAULT_PERCENT[m] for m in percents)
    return "rated load = " + ", ".join(parts) + (f" ({RULE_SOURCE.split(':')[0]})" if default else
                                                  " (user-set percentages)")


#: said on the chart: what limits it and what does not
SCOPE_NOTE = ("STABILITY ONLY: boom, rope and hydraulic strength are not modelled. Where the nominal capacity "
              "governs (open squares, at short radius) the chart shows only that cap, not a structural rating: "
              "a real chart may allow less there.")


def chart_figure(rows, capacity=NOMINAL_CAPACITY):
    """The chart's figure: one panel per support mode; below them, in a caption row of
    its own, the legend and the rule (nothing drawn over the curves)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plots import title

    modes = sorted({int(r["support.mode"]) for r in rows})
    width = 6.2 * len(modes)
    paragraphs = (rule_text(rows) + "; least stable of boom over rear, side and front", SCOPE_NOTE)
    text = "\n".join(textwrap.fill(p, int(14 * width)) for p in paragraphs)   # 9 pt: ~14 characters an inch
    n_lengths = len({r["boom.length_start"] for r in rows})
    caption_height = 0.2 + 0.17 * (max(n_lengths, 2) + text.count("\n") + 1)   # legend rows and text lines [in]
    fig = plt.figure(figsize=(width, 5.2 + caption_height), layout="constrained")
    grid = fig.add_gridspec(2, len(modes), height_ratios=(5.2, caption_height))
    axs = []
    for k, mode in enumerate(modes):
        ax = fig.add_subplot(grid[0, k], sharey=axs[0] if axs else None)
        axs.append(ax)
        for L in sorted({r["boom.length_start"] for r in rows}):
            pts = sorted((r["radius"], r["rated_load"] / 1e3, r["capacity_limited"]) for r in rows
                         if r["support.mode"] == mode and r["boom.length_start"] == L and math.isfinite(r["radius"]))
            if not pts:
                continue
            x, y, lim = map(np.array, zip(*pts))
            line, = ax.plot(x, y, "o-", ms=4, label=f"boom {L:g} m")
            ax.plot(x[lim > 0], y[lim > 0], "s", mfc="none", color=line.get_color(), ms=8, ls="none",
                    label="nominal capacity governs (a cap, not a structural rating)")
        ax.axhline(capacity / 1e3, color="0.4", ls="--", lw=1.0, label=f"nominal capacity {capacity / 1e3:g} t")
        ax.set_title(f"on {MODES[mode]}, 360 deg", fontsize=11)
        ax.set_xlabel("working radius [m]")
        ax.set_ylim(bottom=0.0, top=1.08 * capacity / 1e3)
        ax.grid(True, alpha=0.3)
    axs[0].set_ylabel("rated load (load mass; hook block extra) [t]")
    fig.suptitle(title("Rated load chart", "AD-16"), fontsize=12)
    caption = fig.add_subplot(grid[1, :])
    caption.set_axis_off()
    handles, labels = [], []
    for ax in axs:
        for h, label in zip(*ax.get_legend_handles_labels()):
            if label not in labels:
                handles.append(h)
                labels.append(label)
    order = sorted(range(len(labels)), key=lambda i: not labels[i].startswith("boom "))   # booms, then the cap
    legend = caption.legend([handles[i] for i in order], [labels[i] for i in order], loc="upper center", ncol=2,
                            fontsize=8, frameon=False)
    for handle in legend.legend_handles:            # the squares' entry in black: it stands for every boom
        if handle.get_label().startswith("nominal capacity governs"):
            handle.set_markeredgecolor("black")
    caption.text(0.5, 0.0, text, ha="center", va="bottom", fontsize=9, transform=caption.transAxes)
    return fig


def plot_chart(rows, path, capacity=NOMINAL_CAPACITY) -> Path:
    import matplotlib.pyplot as plt

    from .plots import DPI
    from .results_csv import written_atomically

    fig = chart_figure(rows, capacity)
    with written_atomically(path) as tmp:
        fig.savefig(tmp, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def add_arguments(p):
    p.add_argument("--boom-length", type=float, nargs="+", metavar="M",
                   help=f"boom lengths [m] (default {' '.join(f'{x:g}' for x in DEFAULT_LENGTHS)})")
    p.add_argument("--luff-deg", type=float, nargs="+", metavar="DEG",
                   help=f"luffing angles [deg] (default {' '.join(f'{x:g}' for x in DEFAULT_ANGLES)})")
    p.add_argument("--outriggers-percent", type=float, default=DEFAULT_PERCENT[0], metavar="P",
                   help="rated share of the tipping load on outriggers [%%] (default 85, ASME B30.5)")
    p.add_argument("--tyres-percent", type=float, default=DEFAULT_PERCENT[1], metavar="P",
                   help="rated share of the tipping load on tyres [%%] (default 75, ASME B30.5)")
    p.add_argument("--capacity", type=float, default=NOMINAL_CAPACITY, metavar="KG",
                   help=f"nominal capacity that caps the chart [kg] (default {NOMINAL_CAPACITY:g})")
    p.add_argument("--only", choices=("outriggers", "tyres"), help="one support mode only")
    p.add_argument("--workers", type=int, help="processes (default: cores)")
    p.add_argument("--out", default="out",
                   help="output folder for chart.csv, chart_table.csv and chart.png (default: ./out)")
    p.add_argument("--no-progress", action="store_true", help="no progress report")


class ChartError(ValueError):
    """Bad chart options: one line."""


def main_chart(args) -> int:
    for name, value, lo, hi in (("--outriggers-percent", args.outriggers_percent, 1, 100),
                                ("--tyres-percent", args.tyres_percent, 1, 100)):
        if not lo <= value <= hi:
            raise ChartError(f"{name} {value:g} is outside {lo}..{hi}")
    if not args.capacity > 0:
        raise ChartError(f"--capacity {args.capacity:g} must be positive")
    modes = (0, 1) if args.only is None else ((0,) if args.only == "outriggers" else (1,))
    t0 = time.perf_counter()
    from truck_crane.parameters import ParameterError, resolve_parameters
    for L in args.boom_length or ():
        try:
            resolve_parameters({"boom.length_start": L})
        except ParameterError as exc:
            raise ChartError(f"--boom-length: {exc}") from None
    lengths, angles = args.boom_length or DEFAULT_LENGTHS, args.luff_deg or DEFAULT_ANGLES
    with progress(len(modes) * len(lengths) * len(angles), "chart", "point", not args.no_progress) as bar:
        rows = chart_rows(lengths, angles, {0: args.outriggers_percent, 1: args.tyres_percent}, args.capacity,
                          modes, workers=args.workers, bar=bar)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = write_chart(rows, out / "chart.csv")
    table_path = chart_table.write_table(rows, out / "chart_table.csv", modes)
    png = plot_chart(rows, out / "chart.png", args.capacity)
    print(f"chart: {len(rows)} points in {time.perf_counter() - t0:.1f} s; {rule_text(rows)}; "
          "least stable of boom over rear, side and front")
    for mode in modes:
        sel = [r for r in rows if r["support.mode"] == mode]
        best = max(sel, key=lambda r: r["rated_load"])
        far = max((r for r in sel if math.isfinite(r["radius"])), key=lambda r: r["radius"], default=None)
        text = f"  on {MODES[mode]}: up to {best['rated_load'] / 1e3:.2f} t"
        if far is not None:
            text += (f"; {far['rated_load'] / 1e3:.2f} t at the largest radius {far['radius']:.1f} m "
                     f"(boom {far['boom.length_start']:g} m)")
        print(text)
    for mode in modes:
        for line in chart_table.table_lines(rows, mode, MODES[mode]):
            print(line)
    print(f"wrote {csv_path}, {table_path} and {png}")
    return 0
