"""PNG plots of a scenario result and of a sweep table (matplotlib, Agg backend).

One title scheme everywhere: ``<quantity> - <run name>``.  Every result plot marks
the hoist's start and stop (from the winch motion in the result itself) and the
static value at t = 0 (dotted), and gives each quantity its own axis; a right-hand
axis reads the change from the static value, so the dynamics are visible however
large the static load.  Plots whose columns a CSV lacks (an SSP run records only
the connected variables) are skipped.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["RESULT_PLOTS", "DPI", "plot_result", "plot_sweep", "hoist_interval", "title"]

RESULT_PLOTS = ("support_loads", "boom_deflection", "load_sway", "rope_force", "stability_margin",
                "ground_pressure")
#: written instead when a CSV has none of the columns of RESULT_PLOTS
RECORDED_PLOT = "recorded_variables"
DPI = 150
SUPPORT_NAMES = ("front left", "front right", "rear left", "rear right")
SUPPORT_STYLE = ({"color": "tab:blue", "ls": "-"}, {"color": "tab:orange", "ls": "--"},
                 {"color": "tab:green", "ls": "-"}, {"color": "tab:red", "ls": "--"})


def title(what: str, name: str = "") -> str:
    """``<quantity> - <run name>``: the one title scheme of every plot."""
    return f"{what} - {name}" if name else what


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def hoist_interval(result: np.ndarray, threshold: float = 0.05) -> tuple[float, float]:
    """(start, stop) of the winch motion [s]: the unstretched rope length (or, with a
    rigid rope, q13) changing faster than ``threshold`` times its largest rate (and
    1 mm/s); nan where not found."""
    t = result["time"]
    names = result.dtype.names
    if len(t) < 3:
        return math.nan, math.nan
    series = None
    if "hoist.rope_unstretched" in names and np.ptp(result["hoist.rope_unstretched"]) > 1e-6:
        series = result["hoist.rope_unstretched"]
    elif "q[13]" in names:
        series = result["q[13]"]
    if series is None:
        return math.nan, math.nan
    rate = np.abs(np.gradient(series, t))
    moving = rate > max(1e-3, threshold * rate.max())
    idx = np.flatnonzero(moving)
    if len(idx) == 0:
        return math.nan, math.nan
    start = float(t[max(idx[0] - 1, 0)])
    stop = float(t[min(idx[-1] + 1, len(t) - 1)]) if idx[-1] < len(t) - 2 else math.nan
    return start, stop


def _mark_hoist(ax, hoist, label=True):
    start, stop = hoist
    if math.isfinite(start):
        ax.axvline(start, color="black", ls="-.", lw=1.0, label="hoist start" if label else None)
    if math.isfinite(stop):
        ax.axvline(stop, color="black", ls=(0, (6, 3)), lw=1.0, label="hoist stop" if label else None)


def _delta_axis(ax, ref: float, label: str):
    """Right-hand axis reading the change from ``ref`` (same scale as the left)."""
    sec = ax.secondary_yaxis("right", functions=(lambda y: y - ref, lambda d: d + ref))
    sec.set_ylabel(label)
    return sec


def _figure(n_rows: int, heading: str, warning: str = "", row_height: float = 2.9):
    fig, axs = plt.subplots(n_rows, 1, figsize=(9, row_height * n_rows + 0.6), sharex=True, squeeze=False)
    axs = axs[:, 0]
    fig.suptitle(heading, fontsize=12)
    if warning:
        fig.text(0.5, 0.005, warning, ha="center", va="bottom", color="red", fontsize=10, weight="bold")
    for ax in axs:
        ax.grid(True, alpha=0.3)
    axs[-1].set_xlabel("time [s]")
    return fig, axs


def _has(result, *names):
    return all(n in result.dtype.names for n in names)


def _support_loads(r, t, name, hoist, warning):
    fig, axs = _figure(2, title("Support loads", name), warning)
    for ax, pair, where in zip(axs, ((0, 1), (2, 3)), ("front supports", "rear supports")):
        for i in pair:
            f = r[f"S{i}.force"] / 1e3
            ax.plot(t, f, lw=1.3, label=f"S{i} {SUPPORT_NAMES[i]}", **SUPPORT_STYLE[i])
            ax.axhline(f[0], color=SUPPORT_STYLE[i]["color"], ls=":", lw=0.9)
        ref = float(np.mean([r[f"S{i}.force"][0] for i in pair]) / 1e3)
        lo = min(r[f"S{i}.force"].min() for i in pair) / 1e3
        if lo < 0.1 * ref:
            ax.axhline(0.0, color="red", lw=1.0, label="lift-off (0 kN)")
        ax.set_ylabel(f"{where}\nload [kN]")
        _delta_axis(ax, ref, "change from static\n(mean of the pair) [kN]")
        _mark_hoist(ax, hoist, label=ax is axs[0])
        ax.plot([], [], color="0.3", ls=":", lw=0.9, label="static value (t = 0)")
        ax.legend(fontsize=8, loc="best", ncol=2)
    return fig


def _boom(r, t, name, hoist, warning):
    fig, axs = _figure(2, title("Boom tip elastic deflection", name), warning)
    for ax, col, label in ((axs[0], "boom.deflection_vertical", "in the luffing plane\n(dip q8 x L) [mm]"),
                           (axs[1], "boom.deflection_horizontal", "in the slewing plane\n(q7 x L) [mm]")):
        y = r[col] * 1e3
        ax.plot(t, y, color="tab:blue", lw=1.3)
        ax.axhline(y[0], color="0.3", ls=":", lw=0.9, label="static value (t = 0)")
        ax.set_ylabel(label)
        _delta_axis(ax, float(y[0]), "change [mm]")
        _mark_hoist(ax, hoist)
        ax.legend(fontsize=8, loc="best")
    return fig


def _frequencies(t, y, count=2):
    """Up to ``count`` strongest spectral peaks [Hz] of ``y(t)`` (Hann window, 8x zero
    padding), strongest first, each at least 1.5x apart from the others."""
    if len(t) < 16 or np.ptp(y) <= 0:
        return []
    y = y - y.mean()
    n = 8 * len(y)
    spec = np.abs(np.fft.rfft(y * np.hanning(len(y)), n))
    freq = np.fft.rfftfreq(n, t[1] - t[0])
    peaks = [i for i in range(1, len(spec) - 1) if spec[i] >= spec[i - 1] and spec[i] > spec[i + 1]]
    chosen = []
    for i in sorted(peaks, key=lambda i: -spec[i]):
        if spec[i] < 0.2 * spec[peaks[0] if not chosen else chosen[0]]:
            break
        if all(max(freq[i], freq[j]) / min(freq[i], freq[j]) > 1.5 for j in chosen):
            chosen.append(i)
        if len(chosen) == count:
            break
    return [float(freq[i]) for i in chosen]


def _dominant_frequency(t, y):
    found = _frequencies(t, y, 1)
    return found[0] if found else math.nan


def _sway(r, t, name, hoist, warning):
    fig, axs = _figure(2, title("Load sway angles", name), warning)
    g = 9.81
    # frequencies from the free motion after the hoist stops when there are 3 s of it
    after = t >= hoist[1] if math.isfinite(hoist[1]) and t[-1] - hoist[1] >= 3.0 else np.ones(len(t), bool)
    f_support = _dominant_frequency(t[after], r["S2.force"][after]) if "S2.force" in r.dtype.names else math.nan
    for ax, col, label in ((axs[0], "q[9]", "in the boom plane\nq9 [deg]"),
                           (axs[1], "q[10]", "across the boom plane\nq10 [deg]")):
        y = np.degrees(r[col])
        ax.plot(t, y, color="tab:purple", lw=1.2)
        ax.set_ylabel(label)
        _mark_hoist(ax, hoist)
        note = []
        found = _frequencies(t[after], y[after]) if np.ptp(y) > 1e-6 else []
        if found:
            note.append("components " + ", ".join(f"{f:.2f}" for f in sorted(found)) + " Hz")
        if col == "q[9]" and math.isfinite(f_support):
            note.append(f"support loads {f_support:.2f} Hz")
        if "q[13]" in r.dtype.names:
            length = float(np.median(r["q[13]"][after]))
            f_pendulum = math.sqrt(g / length) / (2 * math.pi)
            note.append(f"free pendulum at l = {length:.1f} m {f_pendulum:.2f} Hz")
        if math.isfinite(f_support) and any(abs(f - f_support) < 0.15 * f_support for f in found):
            note[-1] += f"\nthe {f_support:.2f} Hz part moves with the crane's tilt mode"
        if note:
            ax.text(0.01, 0.97, "; ".join(note), transform=ax.transAxes, va="top", fontsize=8,
                    bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
    return fig


def _rope(r, t, name, hoist, warning, hook_load):
    fig, axs = _figure(1, title("Rope force on the hook", name), warning)
    ax = axs[0]
    f = r["rope.force"] / 1e3
    ax.plot(t, f, color="tab:blue", lw=1.3, label="rope force")
    ax.set_ylabel("rope force [kN]")
    _mark_hoist(ax, hoist)
    k = int(np.argmax(f))
    if hook_load and hook_load > 0:
        w = hook_load / 1e3
        ax.axhline(w, color="0.3", ls=":", lw=1.0, label=f"static hook load {w:.2f} kN")
        sec = ax.secondary_yaxis("right", functions=(lambda y: y / w, lambda p: p * w))
        sec.set_ylabel("dynamic factor F / static hook load [1]")
        ax.annotate(f"peak {f[k]:.2f} kN = {f[k] / w:.3f} x static", (t[k], f[k]), xytext=(10, -14),
                    textcoords="offset points", fontsize=8)
    ax.plot(t[k], f[k], "v", color="tab:red")
    if "load.on_ground" in r.dtype.names and r["load.on_ground"][0] > 0.5:
        off = np.flatnonzero(r["load.on_ground"] < 0.5)
        if len(off):
            ax.axvline(t[off[0]], color="tab:green", lw=1.0, label=f"load leaves the ground ({t[off[0]]:.2f} s)")
    ax.legend(fontsize=8, loc="lower right")
    return fig


def _margin(r, t, name, hoist, warning):
    fig, axs = _figure(1, title("Stability margin", name), warning)
    ax = axs[0]
    ax.plot(t, r["stability.margin"], color="tab:green", lw=1.3, label="margin")
    ax.axhline(0.0, color="red", lw=1.0, label="0: a support lifts off")
    ax.axhline(r["stability.margin"][0], color="0.3", ls=":", lw=0.9, label="static value (t = 0)")
    ax.set_ylabel("smallest support load /\n(weight on supports / 4) [1]")
    ax.set_ylim(min(-0.05, r["stability.margin"].min() - 0.05), max(1.05, r["stability.margin"].max() + 0.05))
    _mark_hoist(ax, hoist)
    zoom = ax.inset_axes([0.1, 0.6, 0.45, 0.3])       # the dynamics on their own scale
    zoom.plot(t, r["stability.margin"], color="tab:green", lw=1.0)
    zoom.axhline(r["stability.margin"][0], color="0.3", ls=":", lw=0.9)
    zoom.set_title("zoom", fontsize=7, pad=2)
    zoom.tick_params(labelsize=7)
    zoom.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return fig


def _pressure(r, t, name, hoist, warning, allowable):
    fig, axs = _figure(1, title("Ground bearing pressure under the supports", name), warning)
    ax = axs[0]
    for i in range(4):
        ax.plot(t, r[f"S{i}.pressure"] / 1e3, lw=1.3, label=f"S{i} {SUPPORT_NAMES[i]}", **SUPPORT_STYLE[i])
    if allowable:
        ax.axhline(allowable / 1e3, color="red", lw=1.0, label=f"allowable {allowable / 1e3:g} kPa")
    ax.set_ylabel("pressure [kPa]")
    _mark_hoist(ax, hoist)
    ax.legend(fontsize=8, loc="best", ncol=2)
    return fig


def _recorded(r, t, name, hoist, warning, columns, most=12):
    shown = columns[:most]
    heading = title("Recorded variables", name) + (f" (first {most} of {len(columns)})" if len(columns) > most else "")
    fig, axs = _figure(len(shown), heading, warning, row_height=1.6)
    for ax, col in zip(axs, shown):
        ax.plot(t, r[col], lw=1.1)
        ax.set_ylabel(col, rotation=0, ha="right", va="center", fontsize=8)
        ax.tick_params(labelsize=7)
    return fig


def has_crane_plots(result: np.ndarray) -> bool:
    """True if ``result`` has the columns of at least one of :data:`RESULT_PLOTS`."""
    need = ([f"S{i}.force" for i in range(4)], ["boom.deflection_vertical", "boom.deflection_horizontal"],
            ["q[9]", "q[10]"], ["rope.force"], ["stability.margin"], [f"S{i}.pressure" for i in range(4)])
    return any(_has(result, *names) for names in need)


def plot_result(result: np.ndarray, out_dir, title: str = "", hook_load: float | None = None,
                warning: str = "", allowable_pressure: float | None = None) -> list[Path]:
    """The result plots whose columns ``result`` has; returns the PNG paths in ``out_dir``.

    ``hook_load`` [N] draws the static hook load and the dynamic-factor axis on the rope
    plot; ``warning`` (e.g. "STATICALLY UNSTABLE ...") is printed in red on every plot;
    ``allowable_pressure`` [Pa] is drawn on the ground-pressure plot.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    r, t = result, result["time"]
    hoist = hoist_interval(r)
    name = title
    jobs = []
    if _has(r, *(f"S{i}.force" for i in range(4))):
        jobs.append(("support_loads", lambda: _support_loads(r, t, name, hoist, warning)))
    if _has(r, "boom.deflection_vertical", "boom.deflection_horizontal"):
        jobs.append(("boom_deflection", lambda: _boom(r, t, name, hoist, warning)))
    if _has(r, "q[9]", "q[10]"):
        jobs.append(("load_sway", lambda: _sway(r, t, name, hoist, warning)))
    if _has(r, "rope.force"):
        jobs.append(("rope_force", lambda: _rope(r, t, name, hoist, warning, hook_load)))
    if _has(r, "stability.margin"):
        jobs.append(("stability_margin", lambda: _margin(r, t, name, hoist, warning)))
    if _has(r, *(f"S{i}.pressure" for i in range(4))):
        jobs.append(("ground_pressure", lambda: _pressure(r, t, name, hoist, warning, allowable_pressure)))
    if not jobs:      # e.g. an SSP run recording only its connections: every column on its own axis
        columns = [n for n in r.dtype.names if n != "time"]
        if not columns:
            raise ValueError("no columns to plot besides time")
        jobs.append(("recorded_variables", lambda: _recorded(r, t, name, hoist, warning, columns)))
    return [_save(make(), out / f"{stem}.png") for stem, make in jobs]


def plot_sweep(table: np.ndarray, out_dir, name: str = "sweep") -> list[Path]:
    """Tipping and rated load against radius per boom length; minimum dynamic support load.

    Statically unstable cases (``statically_stable`` 0) are drawn as red crosses and named
    in the legend.
    """
    from truck_crane.stability import RATED_FRACTION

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
    mode = int(table["support.mode"][0]) if "support.mode" in names else 0
    unstable = table["statically_stable"] == 0 if "statically_stable" in names else np.zeros(len(table), bool)

    def per_length(column, ylabel, what, stem, scale=1e-3, zero_line=False):
        fig, ax = plt.subplots(figsize=(9, 5))
        for L in lengths:
            sel = ref & ((table["boom.length_start"] == L) if L is not None else True)
            rows = table[sel]
            order = np.argsort(rows["radius"])
            ax.plot(rows["radius"][order], rows[column][order] * scale, "o-", ms=4,
                    label=f"boom {L:g} m" if L is not None else None)
        bad = table[unstable & ref]
        if len(bad):
            ax.plot(bad["radius"], np.nan_to_num(bad[column]) * scale, "x", color="red", ms=11, mew=2.5,
                    label=f"statically unstable ({len(bad)} case{'s' if len(bad) > 1 else ''}: load > tipping load; "
                          "drawn at the unloaded hook radius)")
        if zero_line:
            ax.axhline(0.0, color="red", lw=1.0, label="0: a support lifts off")
        ax.set_xlabel("working radius [m]")
        ax.set_ylabel(ylabel)
        ax.set_title(title(what, name))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        paths.append(_save(fig, out / stem))

    per_length("tipping_load", "static tipping load [t]", "Static tipping load", "tipping_load.png")
    per_length("rated_load", "rated load [t]",
               f"Rated load, {100 * RATED_FRACTION[mode]:.0f} % of the tipping load "
               f"({'tyres' if mode else 'outriggers'})", "rated_load_chart.png")
    per_length("min_dynamic_support", "smallest support load [kN]",
               "Smallest support load during the slack-rope lift", "min_dynamic_support.png", zero_line=True)
    return paths
