"""PNG plots of a scenario result and of a sweep table (matplotlib, Agg backend).

One title scheme everywhere: ``<quantity> - <run name>``.  Every result plot marks
each drive's window by its name (from the scenario's commands, or from the drive's
own motion for a CSV without its scenario: :mod:`crane_cosim.drive_events`) and the
static value at t = 0 (dotted), and gives each quantity its own axis; a right-hand
axis reads the change from the static value, so the dynamics are visible however
large the static load.  Nothing is drawn over the curves: legends sit below the
plot, notes above their panel, a zoom is a panel of its own.  A quantity that stays
below what it could show (the sway across the boom plane in a planar lift) is said
to, on a scale that shows it is flat, instead of blowing its round-off up to full
scale.  Plots whose columns a CSV lacks (an SSP run records only the connected
variables) are skipped.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .drive_events import drive_windows  # noqa: E402
from .variable_units import unit_of  # noqa: E402

__all__ = ["RESULT_PLOTS", "DPI", "plot_result", "result_figures", "plot_sweep", "hoist_interval", "title",
           "SWAY_FLOOR_DEG", "DEFLECTION_FLOOR_MM"]

RESULT_PLOTS = ("support_loads", "boom_deflection", "load_sway", "rope_force", "stability_margin",
                "ground_pressure")
#: written instead when a CSV has none of the columns of RESULT_PLOTS
RECORDED_PLOT = "recorded_variables"
DPI = 150
SUPPORT_NAMES = ("front left", "front right", "rear left", "rear right")
SUPPORT_STYLE = ({"color": "tab:blue", "ls": "-"}, {"color": "tab:orange", "ls": "--"},
                 {"color": "tab:green", "ls": "-"}, {"color": "tab:red", "ls": "--"})
DRIVE_COLOURS = {"hoist": "black", "slew": "tab:brown", "luff": "tab:olive", "telescope": "tab:cyan",
                 "travel": "tab:pink"}
#: below these an out-of-plane quantity is said to be, not plotted full scale: 0.01 deg
#: is 1 mm of load travel on 6 m of rope, 1 mm of tip deflection half a percent of the
#: demo lift's dip in the luffing plane (a planar lift shows 1e-4 deg and 0.02 mm)
SWAY_FLOOR_DEG = 0.01
DEFLECTION_FLOOR_MM = 1.0


def title(what: str, name: str = "") -> str:
    """``<quantity> - <run name>``: the one title scheme of every plot."""
    return f"{what} - {name}" if name else what


def _save(fig, path: Path) -> Path:
    from .results_csv import written_atomically
    with written_atomically(path) as tmp:       # a Ctrl-C never leaves half a PNG
        fig.savefig(tmp, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def hoist_interval(result: np.ndarray) -> tuple[float, float]:
    """(start, stop) of the winch's own motion [s] in ``result``; nan where not found."""
    for w in drive_windows(result):
        if w.drive == "hoist":
            return w.start, w.stop
    return math.nan, math.nan


def _mark_events(ax, windows):
    for w in windows:
        colour = DRIVE_COLOURS.get(w.drive, "0.2")
        ax.axvline(w.start, color=colour, ls="-.", lw=1.0, label=f"{w.drive} start ({w.start:.2f} s)")
        if math.isfinite(w.stop):
            ax.axvline(w.stop, color=colour, ls=(0, (6, 3)), lw=1.0, label=f"{w.drive} stop ({w.stop:.2f} s)")


def _delta_axis(ax, ref: float, label: str):
    """Right-hand axis reading the change from ``ref`` (same scale as the left)."""
    sec = ax.secondary_yaxis("right", functions=(lambda y: y - ref, lambda d: d + ref))
    sec.set_ylabel(label)
    return sec


def _figure(n_rows: int, heading: str, row_height: float = 2.9):
    fig, axs = plt.subplots(n_rows, 1, figsize=(9, row_height * n_rows + 0.6), sharex=True, squeeze=False,
                            layout="constrained")
    axs = axs[:, 0]
    fig.suptitle(heading, fontsize=12)
    for ax in axs:
        ax.grid(True, alpha=0.3)
    axs[-1].set_xlabel("time [s]")
    return fig, axs


def _legend_below(fig, axs, warning: str = "", ncol: int = 3):
    """One legend for the figure, below it (never over a curve); ``warning`` in red as its title."""
    handles, labels = [], []
    for ax in axs:
        for h, label in zip(*ax.get_legend_handles_labels()):
            if label not in labels:
                handles.append(h)
                labels.append(label)
    if not labels and not warning:
        return None
    legend = fig.legend(handles, labels, loc="outside lower center", ncol=min(ncol, max(len(labels), 1)),
                        fontsize=8, frameon=False, title=warning or None,
                        title_fontproperties={"size": 10, "weight": "bold"})
    if warning:
        legend.get_title().set_color("red")
    return legend


def _note(ax, text: str):
    """A panel's note above it, left-aligned (outside the data area)."""
    ax.set_title(text, loc="left", fontsize=8)


def _has(result, *names):
    return all(n in result.dtype.names for n in names)


def _below_floor(ax, y, floor, unit, what):
    """If ``|y|`` stays below ``floor``: a scale of +-floor and a note saying so; True then."""
    largest = float(np.nanmax(np.abs(y)))
    if largest >= floor:
        return False
    ax.set_ylim(-floor, floor)
    _note(ax, f"{what} below {floor:g} {unit} throughout (largest {largest:.2g} {unit}): the lift stays in "
              "the boom plane")
    return True


def _support_loads(r, t, name, windows):
    fig, axs = _figure(2, title("Support loads", name))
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
        _mark_events(ax, windows)
    axs[0].plot([], [], color="0.3", ls=":", lw=0.9, label="static value (t = 0)")
    return fig, axs


def _boom(r, t, name, windows):
    fig, axs = _figure(2, title("Boom tip elastic deflection", name))
    for ax, col, label in ((axs[0], "boom.deflection_vertical", "in the luffing plane\n(dip q8 x L) [mm]"),
                           (axs[1], "boom.deflection_horizontal", "in the slewing plane\n(q7 x L) [mm]")):
        y = r[col] * 1e3
        ax.plot(t, y, color="tab:blue", lw=1.3)
        ax.axhline(y[0], color="0.3", ls=":", lw=0.9, label="static value (t = 0)")
        ax.set_ylabel(label)
        if not (col == "boom.deflection_horizontal"
                and _below_floor(ax, y, DEFLECTION_FLOOR_MM, "mm", "deflection across the boom plane")):
            _delta_axis(ax, float(y[0]), "change [mm]")
        _mark_events(ax, windows)
    return fig, axs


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


def _free_motion(t, windows):
    """Rows after the last drive stops, when there are 3 s of them; else every row."""
    stops = [w.stop for w in windows]
    if stops and all(math.isfinite(s) for s in stops) and t[-1] - max(stops) >= 3.0:
        return t >= max(stops)
    return np.ones(len(t), bool)


def _sway(r, t, name, windows):
    fig, axs = _figure(2, title("Load sway angles", name))
    g = 9.81
    after = _free_motion(t, windows)
    f_support = _dominant_frequency(t[after], r["S2.force"][after]) if "S2.force" in r.dtype.names else math.nan
    for ax, col, label, where in ((axs[0], "q[9]", "in the boom plane\nq9 [deg]", "in the boom plane"),
                                  (axs[1], "q[10]", "across the boom plane\nq10 [deg]", "across the boom plane")):
        y = np.degrees(r[col])
        ax.plot(t, y, color="tab:purple", lw=1.2)
        ax.set_ylabel(label)
        _mark_events(ax, windows)
        if _below_floor(ax, y, SWAY_FLOOR_DEG, "deg", f"sway {where}"):
            continue
        note = []
        found = _frequencies(t[after], y[after])
        if found:
            note.append("components " + ", ".join(f"{f:.2f}" for f in sorted(found)) + " Hz")
        if col == "q[9]" and math.isfinite(f_support):
            note.append(f"support loads {f_support:.2f} Hz")
        if "q[13]" in r.dtype.names:
            length = float(np.median(r["q[13]"][after]))
            f_pendulum = math.sqrt(g / length) / (2 * math.pi)
            note.append(f"free pendulum at l = {length:.1f} m {f_pendulum:.2f} Hz")
        if math.isfinite(f_support) and any(abs(f - f_support) < 0.15 * f_support for f in found):
            note[-1] += f"; the {f_support:.2f} Hz part moves with the crane's tilt mode"
        if note:
            _note(ax, "; ".join(note))
    return fig, axs


def _rope(r, t, name, windows, hook_load):
    fig, axs = _figure(1, title("Rope force on the hook", name), row_height=3.6)
    ax = axs[0]
    f = r["rope.force"] / 1e3
    ax.plot(t, f, color="tab:blue", lw=1.3, label="rope force")
    ax.set_ylabel("rope force [kN]")
    _mark_events(ax, windows)
    k = int(np.argmax(f))
    peak = f"peak {f[k]:.2f} kN at {t[k]:.2f} s"
    if hook_load and hook_load > 0:
        w = hook_load / 1e3
        ax.axhline(w, color="0.3", ls=":", lw=1.0, label=f"static hook load {w:.2f} kN")
        sec = ax.secondary_yaxis("right", functions=(lambda y: y / w, lambda p: p * w))
        sec.set_ylabel("dynamic factor F / static hook load [1]")
        peak += f" = {f[k] / w:.3f} x static"
    ax.plot(t[k], f[k], "v", color="tab:red", ls="none", label=peak)
    if "load.on_ground" in r.dtype.names and r["load.on_ground"][0] > 0.5:
        off = np.flatnonzero(r["load.on_ground"] < 0.5)
        if len(off):
            ax.axvline(t[off[0]], color="tab:green", lw=1.0, label=f"load leaves the ground ({t[off[0]]:.2f} s)")
    return fig, axs


def _margin(r, t, name, windows):
    m = r["stability.margin"]
    limits = (min(-0.05, m.min() - 0.05), max(1.05, m.max() + 0.05))
    zoomed = np.ptp(m) < 0.3 * (limits[1] - limits[0])     # dynamics too small to read at full scale
    fig, axs = _figure(2 if zoomed else 1, title("Stability margin", name), row_height=2.9 if zoomed else 3.6)
    for ax in axs:
        ax.plot(t, m, color="tab:green", lw=1.3, label="margin")
        ax.axhline(m[0], color="0.3", ls=":", lw=0.9, label="static value (t = 0)")
        _mark_events(ax, windows)
    full = axs[0]
    full.axhline(0.0, color="red", lw=1.0, label="0: a support lifts off")
    full.set_ylabel("smallest support load /\n(weight on supports / 4) [1]")
    full.set_ylim(*limits)
    if zoomed:
        axs[1].set_ylabel("zoom [1]")
        _note(axs[1], "the same on its own scale: the dynamics")
    return fig, axs


def _pressure(r, t, name, windows, allowable):
    fig, axs = _figure(1, title("Ground bearing pressure under the supports", name), row_height=3.6)
    ax = axs[0]
    for i in range(4):
        ax.plot(t, r[f"S{i}.pressure"] / 1e3, lw=1.3, label=f"S{i} {SUPPORT_NAMES[i]}", **SUPPORT_STYLE[i])
    if allowable:
        ax.axhline(allowable / 1e3, color="red", lw=1.0, label=f"allowable {allowable / 1e3:g} kPa")
    ax.set_ylabel("pressure [kPa]")
    _mark_events(ax, windows)
    return fig, axs


def _recorded(r, t, name, columns, units, most=12):
    shown = columns[:most]
    heading = title("Recorded variables", name) + (f" (first {most} of {len(columns)})" if len(columns) > most else "")
    fig, axs = _figure(len(shown), heading, row_height=1.6)
    for ax, col in zip(axs, shown):
        ax.plot(t, r[col], lw=1.1)
        unit = units.get(col) or unit_of(col)
        ax.set_ylabel(f"{col}\n[{unit}]" if unit else f"{col}\n[unit unknown]", rotation=0, ha="right",
                      va="center", fontsize=8)
        ax.tick_params(labelsize=7)
    return fig, axs


def has_crane_plots(result: np.ndarray) -> bool:
    """True if ``result`` has the columns of at least one of :data:`RESULT_PLOTS`."""
    need = ([f"S{i}.force" for i in range(4)], ["boom.deflection_vertical", "boom.deflection_horizontal"],
            ["q[9]", "q[10]"], ["rope.force"], ["stability.margin"], [f"S{i}.pressure" for i in range(4)])
    return any(_has(result, *names) for names in need)


def result_figures(result: np.ndarray, title: str = "", hook_load: float | None = None, warning: str = "",
                   allowable_pressure: float | None = None, commands=None, units=None) -> list[tuple[str, object]]:
    """(stem, figure) of every result plot ``result`` has the columns of (see :func:`plot_result`)."""
    r, t = result, result["time"]
    windows = drive_windows(r, commands)
    name = title
    jobs = []
    if _has(r, *(f"S{i}.force" for i in range(4))):
        jobs.append(("support_loads", lambda: _support_loads(r, t, name, windows)))
    if _has(r, "boom.deflection_vertical", "boom.deflection_horizontal"):
        jobs.append(("boom_deflection", lambda: _boom(r, t, name, windows)))
    if _has(r, "q[9]", "q[10]"):
        jobs.append(("load_sway", lambda: _sway(r, t, name, windows)))
    if _has(r, "rope.force"):
        jobs.append(("rope_force", lambda: _rope(r, t, name, windows, hook_load)))
    if _has(r, "stability.margin"):
        jobs.append(("stability_margin", lambda: _margin(r, t, name, windows)))
    if _has(r, *(f"S{i}.pressure" for i in range(4))):
        jobs.append(("ground_pressure", lambda: _pressure(r, t, name, windows, allowable_pressure)))
    if not jobs:      # e.g. an SSP run recording only its connections: every column on its own axis
        columns = [n for n in r.dtype.names if n != "time"]
        if not columns:
            raise ValueError("no columns to plot besides time")
        jobs.append((RECORDED_PLOT, lambda: _recorded(r, t, name, columns, dict(units or {}))))
    out = []
    for stem, make in jobs:
        fig, axs = make()
        _legend_below(fig, axs, warning)
        out.append((stem, fig))
    return out


def plot_result(result: np.ndarray, out_dir, title: str = "", hook_load: float | None = None,
                warning: str = "", allowable_pressure: float | None = None, commands=None,
                units=None) -> list[Path]:
    """The result plots whose columns ``result`` has; returns the PNG paths in ``out_dir``.

    ``hook_load`` [N] draws the static hook load and the dynamic-factor axis on the rope
    plot; ``warning`` (e.g. "STATICALLY UNSTABLE ...") is printed in red on every plot;
    ``allowable_pressure`` [Pa] is drawn on the ground-pressure plot; ``commands`` (the
    scenario's) set the drive windows marked (default: from the result's motion);
    ``units`` (column -> unit, e.g. the CSV's units sidecar) label recorded variables.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = result_figures(result, title, hook_load, warning, allowable_pressure, commands, units)
    return [_save(fig, out / f"{stem}.png") for stem, fig in figures]


def plot_sweep(table: np.ndarray, out_dir, name: str = "sweep") -> list[Path]:
    """Tipping and rated load against radius per boom length; minimum dynamic support load
    (see :func:`sweep_figures`); returns the PNG paths in ``out_dir``."""
    from .sweep_plots import sweep_figures

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [_save(fig, out / stem) for stem, fig in sweep_figures(table, name)]

