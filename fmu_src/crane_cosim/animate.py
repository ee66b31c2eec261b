"""``truck-crane animate RESULT.csv``: the crane moving, side and top view, as a GIF (and MP4).

Every frame is drawn from the result's own generalized coordinates ``q[0]..q[17]``
through the model's kinematic chain (:meth:`truck_crane.model.CraneModel` generators):
chassis and outrigger pads (compressions q0..q3), the deflected boom (its mass points
on the elastic line, q7/q8), the rope and the load (q9, q10, q13), slewing and luffing
(q11, q12), telescoping (q15).  True scale by default; ``--exaggerate`` scales the
structure's elastic deformations (the load stays at its true position) and the factor
is printed on the picture.  The support loads S0..S3 of the
result are drawn as bars beside the views, red while a support is lifted.

The geometry (pad positions, boom foot, counterweight) comes from the parameters: the
AD-16 set, or the overrides of ``--scenario`` (the scenario the result was run with).
Each frame is drawn once per file: the figure's static part (axes, ticks, labels,
legend) once, then only what moves, on matplotlib's Agg canvas (blitting); the GIF is
written with Pillow, the MP4 (where ``ffmpeg`` is on PATH) by ffmpeg from the raw
frames. Both go to a temporary name first and replace the file only when complete.
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

__all__ = ["ELASTIC", "frame_geometry", "animate", "add_arguments", "main_animate"]

#: coordinates drawn exaggerated: support compressions, chassis beams, boom dips, bearing tilt
ELASTIC = (0, 1, 2, 3, 4, 5, 6, 7, 8, 14)
G_ORIGIN, G_E1, G_E3, G_TIP, G_LOAD = 0, 1, 3, 13, 14
BOOM_POINTS = range(4, 13)
NAMES = ("S0 front left", "S1 front right", "S2 rear left", "S3 rear right")


def _pads(v) -> np.ndarray:
    """(4, 2) x, y of the supports S0..S3 (front left, front right, rear left, rear right)."""
    if v["support.mode"] == 1:
        fx, rx, w = v["support.tyre_front_x"], v["support.tyre_rear_x"], v["support.tyre_track"]
    else:
        fx, rx, w = v["support.outrigger_front_x"], v["support.outrigger_rear_x"], v["support.outrigger_span"]
    return np.array([[fx, w / 2], [fx, -w / 2], [rx, w / 2], [rx, -w / 2]])


def frame_geometry(model, q, exaggerate: float = 1.0) -> dict:
    """Points to draw for coordinates ``q`` (ground frame, m).

    Returns ``pads`` (4, 3) (z: the ground under the pad minus its compression),
    ``chassis`` (4, 3) the chassis corners above the pads, ``turntable`` (3,),
    ``boom`` (n, 3) foot to tip along the deflected elastic line, ``tip``, ``load``
    and ``counterweight`` (3,).  ``exaggerate`` scales the structure's deformations
    only: the load stays where the result has it, so that it is never drawn below the
    ground or lifted early (hung from an exaggerated tip it would drop by the factor
    times the tip's dip).
    """
    v = model.par
    qv = np.array(q, dtype=float)
    qv[list(ELASTIC)] *= exaggerate
    r, _, _ = model.eom.generators(qv, np.zeros(len(qv)), model.p)
    r = np.asarray(r).reshape(-1, 3)
    if exaggerate != 1.0:
        true, _, _ = model.eom.generators(np.asarray(q, dtype=float), np.zeros(len(qv)), model.p)
        r[G_LOAD] = np.asarray(true).reshape(-1, 3)[G_LOAD]
    o, e1, e3 = r[G_ORIGIN], r[G_E1], r[G_E3]
    foot = o + v["boom.foot_x"] * e1 + v["boom.foot_z"] * e3
    pts = sorted((r[k] for k in BOOM_POINTS), key=lambda p: float(np.linalg.norm(p - foot)))
    xy = _pads(v)
    dz = -qv[:4]
    pads = np.column_stack([xy, dz])
    chassis = np.column_stack([xy, dz + v["chassis.height"]])
    return {"pads": pads, "chassis": chassis, "turntable": o, "boom": np.vstack([foot, *pts, r[G_TIP]]),
            "tip": r[G_TIP], "load": r[G_LOAD],
            "counterweight": o + v["counterweight.x"] * e1 + v["counterweight.z"] * e3}


def _frames(t: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """Row indices of the result shown at ``fps`` frames per second of video."""
    times = np.arange(t[0], t[-1] + 1e-9, speed / fps)
    return np.unique(np.clip(np.searchsorted(t, times), 0, len(t) - 1))


def lifted_shown(lifted: np.ndarray, rows: np.ndarray, hold: int) -> np.ndarray:
    """(frames, 4): support i drawn as lifted in frame j.

    A support counts as lifted in a frame if it was lifted at any row since the frame
    before (a short lift-off between two frames is not skipped), and stays drawn so for
    ``hold`` frames after (half a second of video, however short the lift-off).
    """
    seen = np.zeros((len(rows), lifted.shape[1]), bool)
    previous = -1
    for j, k in enumerate(rows):
        seen[j] = lifted[previous + 1:k + 1].any(axis=0) if k > previous else lifted[k]
        previous = k
    shown = seen.copy()
    for lag in range(1, max(hold, 1)):
        shown[lag:] |= seen[:-lag]
    return shown


def boom_direction(geometry: dict) -> np.ndarray:
    """Unit horizontal vector from the boom foot towards its tip: the side view's axis."""
    d = geometry["boom"][-1, :2] - geometry["boom"][0, :2]
    n = float(np.hypot(*d))
    return d / n if n > 1e-9 else np.array([1.0, 0.0])


def _along(points, origin, u):
    """(distance along ``u`` from ``origin``, height) of ``points`` (..., 3)."""
    p = np.asarray(points, float)
    return (p[..., :2] - origin) @ u, p[..., 2]


#: what the colours stand for: (label, line style keywords) of the legend
LEGEND = (("chassis and outriggers", {"color": "0.25", "lw": 3}), ("stand, counterweight", {"color": "0.45", "lw": 3}),
          ("boom (deflected)", {"color": "orange", "lw": 3}), ("rope", {"color": "k", "lw": 0.8}),
          ("load", {"color": "tab:blue", "marker": "s", "ls": "none", "ms": 8}),
          ("support on the ground", {"color": "tab:green", "marker": "o", "ls": "none", "ms": 8}),
          ("support lifted (held 0.5 s)", {"color": "red", "marker": "o", "ls": "none", "ms": 8}))


def _lifted(result, q) -> np.ndarray:
    if all(f"S{i}.lifted" in result.dtype.names for i in range(4)):
        return np.column_stack([result[f"S{i}.lifted"] > 0.5 for i in range(4)])
    return q[:, :4] <= 0.0


class _Frames:
    """The figure and the per-frame drawing of an animation."""

    def __init__(self, plt, result, model, fps, speed, exaggerate, title):
        from .plots import title as plot_title

        need = [f"q[{i}]" for i in range(18)]
        t = result["time"]
        self.t = t
        q = np.column_stack([result[n] for n in need])
        self.forces = (np.column_stack([result[f"S{i}.force"] for i in range(4)]) / 1e3
                       if all(f"S{i}.force" in result.dtype.names for i in range(4)) else None)
        self.rows = _frames(t, fps, speed)
        self.geo = [frame_geometry(model, q[k], exaggerate) for k in self.rows]
        self.lifted = lifted_shown(_lifted(result, q), self.rows, math.ceil(0.5 * fps))
        self.origin = self.geo[0]["turntable"][:2]
        self.dirs = [boom_direction(g) for g in self.geo]
        scale = ("true scale" if exaggerate == 1.0 else
                 f"structure deformations x {exaggerate:g}, load at its true position")
        self.heading = f"{plot_title('Crane motion', title)}   ({scale})"
        self._figure(plt)

    def _figure(self, plt):
        every = np.vstack([np.vstack([g["pads"], g["boom"], g["load"], g["counterweight"]]) for g in self.geo])
        lo, hi = every.min(axis=0) - 1.0, every.max(axis=0) + 1.0
        side_s = np.concatenate([_along(np.vstack([g["pads"], g["chassis"], g["boom"], g["load"], g["counterweight"]]),
                                        self.origin, u)[0] for g, u in zip(self.geo, self.dirs)])
        fig, (side, top, bars) = plt.subplots(1, 3, figsize=(13, 6.2), width_ratios=(4.2, 3.3, 1.2),
                                              layout="constrained")
        self.fig, self.side, self.bars = fig, side, bars
        fig.suptitle(self.heading, fontsize=12)
        side.set(xlim=(side_s.min() - 1.0, side_s.max() + 1.0), ylim=(min(lo[2], -0.5), hi[2]), aspect="equal",
                 xlabel="along the boom from the slewing axis [m]", ylabel="z [m]")
        top.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), aspect="equal", xlabel="x [m] (forward)",
                ylabel="y [m] (left)", title="top view")
        for ax in (side, top):
            ax.grid(True, alpha=0.3)
        side.axhline(0.0, color="saddlebrown", lw=1.5)
        style = dict(LEGEND)
        (self.s_chassis,) = side.plot([], [], **style["chassis and outriggers"])
        (self.s_legs,) = side.plot([], [], color="0.25", lw=2)
        (self.s_stand,) = side.plot([], [], **style["stand, counterweight"])
        (self.s_boom,) = side.plot([], [], marker="o", ms=2, **style["boom (deflected)"])
        (self.s_rope,) = side.plot([], [], **style["rope"])
        (self.s_load,) = side.plot([], [], "s", color="tab:blue", ms=10)
        (self.s_cw,) = side.plot([], [], "s", color="0.4", ms=12)
        self.s_pads = side.scatter([], [], s=40, c="tab:green", zorder=3)
        (self.t_chassis,) = top.plot([], [], color="0.25", lw=2)
        (self.t_boom,) = top.plot([], [], color="orange", lw=3)
        (self.t_rope,) = top.plot([], [], color="k", lw=0.8)
        (self.t_load,) = top.plot([], [], "s", color="tab:blue", ms=10)
        pads0 = self.geo[0]["pads"]
        self.t_pads = top.scatter(pads0[:, 0], pads0[:, 1], s=80, c="tab:green", zorder=3)
        for i, (x, y) in enumerate(pads0[:, :2]):
            top.annotate(f"S{i}", (x, y), xytext=(6, 6), textcoords="offset points", fontsize=8)
        self.bar_artists = None
        self.caption = None
        if self.forces is not None:
            self.bar_artists = bars.bar(range(4), self.forces[0], color="tab:green")
            bars.set(xticks=range(4), xticklabels=[f"S{i}" for i in range(4)], ylim=(0, 1.1 * self.forces.max()),
                     ylabel="support load [kN]", title="support loads")
            # a text of the axes, not its x label: an axis draws its label itself, so a
            # changing label could not be left out of the static background
            self.caption = bars.text(0.5, -0.06, "", transform=bars.transAxes, ha="center", va="top")
            bars.plot(range(4), self.forces[0], "_", color="k", ms=18, mew=1.5, label="t = 0")
            bars.grid(True, axis="y", alpha=0.3)
        else:
            bars.set_axis_off()
        handles = [plt.Line2D([], [], **kw) for _, kw in LEGEND]
        if self.forces is not None:
            handles.append(plt.Line2D([], [], color="k", marker="_", ls="none", ms=12, mew=1.5))
        labels = [label for label, _ in LEGEND] + (["support load at t = 0"] if self.forces is not None else [])
        fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=8, frameon=False)
        self.draw(0)
        fig.canvas.draw()
        fig.set_layout_engine("none")           # the layout of frame 0 for every frame: no jitter
        self.moving = [self.s_chassis, self.s_legs, self.s_stand, self.s_boom, self.s_rope, self.s_load,
                       self.s_cw, self.s_pads, self.t_chassis, self.t_boom, self.t_rope, self.t_load,
                       self.t_pads, side.title, fig.suptitle(self.heading)]
        self.moving += list(self.bar_artists or []) + ([self.caption] if self.caption is not None else [])
        for artist in self.moving:
            artist.set_animated(True)

    def render(self, dpi: float, n: int):
        """Frames 0..n-1 as RGBA arrays at ``dpi``: the static part drawn once, then per
        frame only what moves (each array is valid until the next is made)."""
        fig = self.fig
        fig.set_dpi(dpi)
        fig.canvas.draw()
        background = fig.canvas.copy_from_bbox(fig.bbox)
        for j in range(n):
            fig.canvas.restore_region(background)
            self.draw(j)
            for artist in self.moving:
                fig.draw_artist(artist)
            yield np.asarray(fig.canvas.buffer_rgba())

    def draw(self, j):
        g, k, u = self.geo[j], self.rows[j], self.dirs[j]
        c = g["chassis"]
        ring = c[[0, 1, 3, 2, 0]]
        along = lambda p: _along(p, self.origin, u)     # noqa: E731
        self.s_chassis.set_data(*along(ring))
        legs = np.full((12, 3), np.nan)
        legs[0::3], legs[1::3] = g["pads"], c
        self.s_legs.set_data(*along(legs))
        self.s_pads.set_offsets(np.column_stack(along(g["pads"])))
        self.s_stand.set_data(*along(np.vstack([g["counterweight"], g["turntable"], g["boom"][0]])))
        self.s_boom.set_data(*along(g["boom"]))
        self.s_rope.set_data(*along(np.vstack([g["tip"], g["load"]])))
        self.s_load.set_data(*[[v] for v in along(g["load"])])
        self.s_cw.set_data(*[[v] for v in along(g["counterweight"])])
        slew = math.degrees(math.atan2(u[1], u[0]))
        self.side.set_title(f"side view in the boom plane (at {slew:+.0f} deg from x)")
        self.t_chassis.set_data(ring[:, 0], ring[:, 1])
        self.t_boom.set_data(g["boom"][:, 0], g["boom"][:, 1])
        self.t_rope.set_data([g["tip"][0], g["load"][0]], [g["tip"][1], g["load"][1]])
        self.t_load.set_data([g["load"][0]], [g["load"][1]])
        lifted = self.lifted[j]
        colours = ["red" if x else "tab:green" for x in lifted]
        self.t_pads.set_color(colours)
        self.s_pads.set_color(colours)
        names = ", ".join(f"S{i}" for i in range(4) if lifted[i])
        self.fig.suptitle(f"{self.heading}   t = {self.t[k]:5.2f} s", fontsize=12)
        if self.caption is not None:
            self.caption.set_text(f"{names} lifted" if names else "none lifted")
            self.caption.set_color("red" if names else "black")
        if self.bar_artists is not None:
            for i, b in enumerate(self.bar_artists):
                b.set_height(self.forces[k, i])
                b.set_color(colours[i])


def _write_gif(frames, path: Path, fps: float, dpi: float, n: int, tick):
    from PIL import Image
    images = []
    for rgba in frames.render(dpi, n):
        images.append(Image.fromarray(rgba).copy())
        tick()
    partial = path.with_name(path.name + ".partial")
    images[0].save(partial, format="GIF", save_all=True, append_images=images[1:],
                   duration=int(1000 / fps), loop=0)
    os.replace(partial, path)


def _write_mp4(frames, path: Path, fps: float, dpi: float, n: int, tick, ffmpeg: str):
    width, height = (int(round(v)) for v in frames.fig.get_size_inches() * dpi)
    partial = path.with_name(path.name + ".partial")
    # H.264 in yuv420p (what players take) needs even sides: pad by a pixel where odd
    argv = [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{width}x{height}",
            "-r", f"{fps:g}", "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-vcodec", "libx264",
            "-pix_fmt", "yuv420p", "-f", "mp4", str(partial)]
    proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        try:
            for rgba in frames.render(dpi, n):
                proc.stdin.write(rgba.tobytes())
                tick()
            proc.stdin.close()
        except BrokenPipeError:         # ffmpeg ended early: its own message says why
            pass
        err = proc.stderr.read().decode(errors="replace").strip()
        if proc.wait() != 0 or not proc.stdin.closed:
            raise OSError(f"ffmpeg could not write {path}: {err.splitlines()[-1] if err else proc.returncode}")
        os.replace(partial, path)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pipe in (proc.stdin, proc.stderr):
            try:
                pipe.close()
            except BrokenPipeError:     # the unwritten rest of a frame ffmpeg did not take
                pass
        if partial.exists():
            partial.unlink()


def animate(result: np.ndarray, out_path, parameters=None, fps: float = 10.0, speed: float = 1.0,
            exaggerate: float = 1.0, title: str = "", mp4: bool = True, show_progress: bool = False) -> list[Path]:
    """Write the animation to ``out_path`` (.gif) and, where ffmpeg exists, beside it as .mp4."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from truck_crane.model import CraneModel

    from .progress import progress

    missing = [f"q[{i}]" for i in range(18) if f"q[{i}]" not in result.dtype.names]
    if missing:
        raise ValueError(f"the result has no {missing[0]} (animate needs q[0]..q[17])")
    frames = _Frames(plt, result, CraneModel(dict(parameters or {})), fps, speed, exaggerate, title)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    ffmpeg = shutil.which("ffmpeg") if mp4 else None
    targets = [out] + ([out.with_suffix(".mp4")] if ffmpeg else [])
    n = len(frames.rows)
    try:
        with progress(n * len(targets), "animate", "frame", show_progress) as bar:
            _write_gif(frames, out, fps, 80, n, lambda: bar.update(1))
            if ffmpeg:
                _write_mp4(frames, targets[1], fps, 120, n, lambda: bar.update(1), ffmpeg)
    finally:
        plt.close(frames.fig)
    return targets


def add_arguments(p):
    p.add_argument("csv", metavar="RESULT.csv", help="a result CSV with q[0]..q[17] (demo, run, fmpy, ssp run)")
    p.add_argument("--out", metavar="FILE.gif", help="animation file (default: the CSV's name with .gif)")
    p.add_argument("--scenario", metavar="SCENARIO",
                   help="the scenario the result came from (its parameters set the geometry; default AD-16)")
    p.add_argument("--fps", type=float, default=10.0, help="frames per second (default 10)")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second of video (default 1)")
    p.add_argument("--exaggerate", type=float, default=1.0,
                   help="factor on the structure's elastic deformations drawn (default 1: true "
                        "scale); the load is always drawn at its true position")
    p.add_argument("--no-mp4", action="store_true", help="GIF only, even where ffmpeg exists")
    p.add_argument("--no-progress", action="store_true", help="no progress report")


def main_animate(args, load_scenario_parameters) -> int:
    """``truck-crane animate``; ``load_scenario_parameters(text)`` resolves ``--scenario``."""
    from .results_csv import read_csv

    for name in ("fps", "speed", "exaggerate"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"--{name} {value:g} must be positive")
    path = Path(args.csv)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    result = read_csv(path, crane_names=True)
    params, name = {}, path.stem
    if args.scenario:       # a Scenario or its parameters: the title is the scenario's name
        loaded = load_scenario_parameters(args.scenario)
        params = getattr(loaded, "parameters", loaded)
        name = getattr(loaded, "name", None) or Path(args.scenario).stem
    out = Path(args.out) if args.out else path.with_suffix(".gif")
    files = animate(result, out, params, args.fps, args.speed, args.exaggerate, title=name,
                    mp4=not args.no_mp4, show_progress=not args.no_progress)
    print("wrote " + ", ".join(str(f) for f in files))
    return 0
