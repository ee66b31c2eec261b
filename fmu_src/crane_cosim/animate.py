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
GIF through matplotlib's Pillow writer; an MP4 as well when ``ffmpeg`` is on PATH.
"""
from __future__ import annotations

import math
import shutil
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


def animate(result: np.ndarray, out_path, parameters=None, fps: float = 10.0, speed: float = 1.0,
            exaggerate: float = 1.0, title: str = "", mp4: bool = True) -> list[Path]:
    """Write the animation to ``out_path`` (.gif) and, where ffmpeg exists, beside it as .mp4."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FFMpegWriter, PillowWriter

    from truck_crane.model import CraneModel

    from .plots import title as plot_title

    need = [f"q[{i}]" for i in range(18)]
    missing = [n for n in need if n not in result.dtype.names]
    if missing:
        raise ValueError(f"the result has no {missing[0]} (animate needs q[0]..q[17])")
    model = CraneModel(dict(parameters or {}))
    t = result["time"]
    q = np.column_stack([result[n] for n in need])
    forces = (np.column_stack([result[f"S{i}.force"] for i in range(4)]) / 1e3
              if all(f"S{i}.force" in result.dtype.names for i in range(4)) else None)
    rows = _frames(t, fps, speed)
    geo = [frame_geometry(model, q[k], exaggerate) for k in rows]

    every = np.vstack([np.vstack([g["pads"], g["boom"], g["load"], g["counterweight"]]) for g in geo])
    lo, hi = every.min(axis=0) - 1.0, every.max(axis=0) + 1.0
    fig = plt.figure(figsize=(12, 5.6))
    side = fig.add_axes([0.05, 0.1, 0.42, 0.78])
    top = fig.add_axes([0.52, 0.1, 0.3, 0.78])
    bars = fig.add_axes([0.87, 0.1, 0.11, 0.78])
    heading = plot_title("Crane motion", title)
    scale = ("true scale" if exaggerate == 1.0 else
             f"structure deformations x {exaggerate:g}, load at its true position")
    fig.suptitle(f"{heading}   ({scale})", fontsize=12)
    side.set(xlim=(lo[0], hi[0]), ylim=(min(lo[2], -0.5), hi[2]), aspect="equal",
             xlabel="x [m] (forward)", ylabel="z [m]", title="side view")
    top.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), aspect="equal", xlabel="x [m]", ylabel="y [m] (left)",
            title="top view")
    for ax in (side, top):
        ax.grid(True, alpha=0.3)
    side.axhline(0.0, color="saddlebrown", lw=1.5)
    (s_chassis,) = side.plot([], [], color="0.25", lw=4)
    (s_legs,) = side.plot([], [], color="0.25", lw=2)
    (s_stand,) = side.plot([], [], color="0.45", lw=3)
    (s_boom,) = side.plot([], [], color="orange", lw=3, marker="o", ms=2)
    (s_rope,) = side.plot([], [], color="k", lw=0.8)
    (s_load,) = side.plot([], [], "s", color="tab:blue", ms=10)
    (s_cw,) = side.plot([], [], "s", color="0.4", ms=12)
    (t_chassis,) = top.plot([], [], color="0.25", lw=2)
    (t_boom,) = top.plot([], [], color="orange", lw=3)
    (t_rope,) = top.plot([], [], color="k", lw=0.8)
    (t_load,) = top.plot([], [], "s", color="tab:blue", ms=10)
    t_pads = top.scatter(geo[0]["pads"][:, 0], geo[0]["pads"][:, 1], s=80, c="tab:green", zorder=3)
    for i, (x, y) in enumerate(geo[0]["pads"][:, :2]):
        top.annotate(f"S{i}", (x, y), xytext=(6, 6), textcoords="offset points", fontsize=8)
    clock = side.text(0.02, 0.95, "", transform=side.transAxes, fontsize=10)
    bar_artists = None
    if forces is not None:
        bar_artists = bars.bar(range(4), forces[0], color="tab:green")
        bars.set(xticks=range(4), xticklabels=[f"S{i}" for i in range(4)], ylim=(0, 1.1 * forces.max()),
                 ylabel="support load [kN]", title="support loads")
        bars.plot(range(4), forces[0], "_", color="k", ms=18, mew=1.5, label="t = 0")
        bars.legend(fontsize=7, loc="upper left")
        bars.grid(True, axis="y", alpha=0.3)
    else:
        bars.set_axis_off()

    def draw(j):
        g, k = geo[j], rows[j]
        c = g["chassis"]
        ring = c[[0, 1, 3, 2, 0]]
        s_chassis.set_data(c[[2, 0], 0], c[[2, 0], 2])
        legs = np.full((6, 3), np.nan)
        legs[[0, 3]], legs[[1, 4]] = g["pads"][[0, 2]], c[[0, 2]]
        s_legs.set_data(legs[:, 0], legs[:, 2])
        stand = np.vstack([g["counterweight"], g["turntable"], g["boom"][0]])
        s_stand.set_data(stand[:, 0], stand[:, 2])
        s_boom.set_data(g["boom"][:, 0], g["boom"][:, 2])
        s_rope.set_data([g["tip"][0], g["load"][0]], [g["tip"][2], g["load"][2]])
        s_load.set_data([g["load"][0]], [g["load"][2]])
        s_cw.set_data([g["counterweight"][0]], [g["counterweight"][2]])
        t_chassis.set_data(ring[:, 0], ring[:, 1])
        t_boom.set_data(g["boom"][:, 0], g["boom"][:, 1])
        t_rope.set_data([g["tip"][0], g["load"][0]], [g["tip"][1], g["load"][1]])
        t_load.set_data([g["load"][0]], [g["load"][1]])
        lifted = q[k, :4] <= 0.0
        t_pads.set_color(["red" if x else "tab:green" for x in lifted])
        clock.set_text(f"t = {t[k]:5.2f} s")
        if bar_artists is not None:
            for i, b in enumerate(bar_artists):
                b.set_height(forces[k, i])
                b.set_color("red" if lifted[i] else "tab:green")
        return []

    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    targets = [(out, PillowWriter(fps=fps), 80)]
    if mp4 and shutil.which("ffmpeg"):
        targets.append((out.with_suffix(".mp4"), FFMpegWriter(fps=fps), 120))
    try:
        for path, writer, dpi in targets:      # one draw per frame (FuncAnimation.save draws twice)
            with writer.saving(fig, str(path), dpi):
                for j in range(len(rows)):
                    draw(j)
                    writer.grab_frame()
    finally:
        plt.close(fig)
    return [path for path, _, _ in targets]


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
    params = load_scenario_parameters(args.scenario) if args.scenario else {}
    out = Path(args.out) if args.out else path.with_suffix(".gif")
    files = animate(result, out, params, args.fps, args.speed, args.exaggerate, title=path.stem,
                    mp4=not args.no_mp4)
    print("wrote " + ", ".join(str(f) for f in files))
    return 0
