"""Stability sweeps: static support loads, tipping and rated load, dynamic lift-off check.

A case is one point of the product grid over boom length, luffing angle (radius),
slew angle, load mass and ground stiffness (or any parameters, from a TOML grid).
For each case:

- ``radius``, ``S0..S3.static``: :func:`truck_crane.stability.working_radius` and
  :func:`~truck_crane.stability.static_support_forces` (load hanging);
- ``tipping_load``: :func:`~truck_crane.stability.tipping_load`; ``rated_load`` by
  the percentage rule of :data:`~truck_crane.stability.RATED_FRACTION` (85 % on
  outriggers, 75 % on tyres; what ``rated_load`` computes, without a second bisection);
- ``statically_stable``: 0 when the load mass exceeds the tipping load;
- ``min_dynamic_support``: smallest support load during the slack-rope lift (lift
  case 3, hoisting at the rated 0.25 m/s from 0.5 s) through the TruckCrane FMU,
  simulated until the load has been clear of the ground for 2 s (at most
  ``[lift] duration``, 15 s); ``dynamic_lift_off`` 1 if a support lifted off;
  ``load_clear_at`` the time the load left the ground, empty (NaN) if it never did.

Cases run on dask.distributed (an embedded LocalCluster, one single-threaded process
per core, or ``--scheduler ADDRESS``).  Each worker process loads the FMU once
(:data:`_WORKER_FMUS`) and resets it between cases.

Grid TOML::

    [grid]                              # parameter name = list of values (product)
    "boom.length_start" = [8.0, 12.0]
    "luff.angle_start" = [0.7, 0.9, 1.1]
    [fixed]                             # overrides common to every case
    "support.mode" = 0
    [lift]
    duration = 15.0                     # s, longest dynamic lift
    hoist_speed = 0.25                  # m/s
"""
from __future__ import annotations

import itertools
import logging
import math
import os
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from truck_crane import stability
from truck_crane.parameters import PARAMETERS, ParameterError, resolve_parameters
from truck_crane.scenarios import HOIST_SPEED, HOIST_START
from truck_crane.statics import EquilibriumError

from .drive import SignalInputs, TimeGrid, drive, stopped_early
from .fmu_run import CraneFmu, FmuRunError, ensure_fmu
from .fmu_session import FmuRefused
from .interrupts import DeferredInterrupt
from .plots import plot_sweep
from .results_csv import CsvWriter

__all__ = ["SweepError", "grid_cases", "evaluate_case", "run_sweep", "table_array", "write_table",
           "main_sweep", "add_arguments"]

AXES = {  # CLI option -> (parameter, unit conversion to SI)
    "boom_length": ("boom.length_start", 1.0),
    "luff_deg": ("luff.angle_start", math.pi / 180),
    "slew_deg": ("slew.angle_start", math.pi / 180),
    "load_mass": ("load.mass", 1.0),
    "ground_stiffness": ("ground.stiffness", 1.0),
}
#: the option's own unit, in which its errors speak
AXIS_UNITS = {"boom_length": "m", "luff_deg": "deg", "slew_deg": "deg", "load_mass": "kg",
              "ground_stiffness": "N/m"}
RESULT_COLUMNS = ("radius", "statically_stable", "S0.static", "S1.static", "S2.static", "S3.static", "tipping_load",
                  "rated_load", "min_dynamic_support", "dynamic_lift_off", "load_clear_at")
LIFT_DURATION = 15.0     # s, longest dynamic lift
AFTER_CLEAR = 2.0        # s, simulated after the load leaves the ground (the dynamic peak comes within it)
STEP = 0.01


class SweepError(ValueError):
    """A malformed grid (file or options): one-line message."""


class SweepStopped(Exception):
    """The sweep ended early (Ctrl-C, or a case the FMU could not run): ``rows`` are
    the finished cases, in case order, ``cause`` the exception that stopped it."""

    def __init__(self, rows, total, cause):
        super().__init__(str(cause))
        self.rows, self.total, self.cause = rows, total, cause


# ------------------------------------------------------------------------ grid
def grid_cases(grid: dict, fixed: dict | None = None) -> list[dict]:
    """Parameter dicts of the product grid (``grid``: name -> values), ``fixed`` merged in."""
    for name, values in grid.items():
        if name not in PARAMETERS:
            raise SweepError(f"grid.{name}: not a parameter of the model")
        if not values:
            raise SweepError(f"grid.{name}: needs at least one value")
    names = list(grid)
    cases = [dict(fixed or {}, **dict(zip(names, combo))) for combo in itertools.product(*grid.values())]
    for case in cases:
        resolve_parameters(case)         # ParameterError names the value out of range
    return cases


def load_grid(path) -> tuple[dict, dict, dict]:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise SweepError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise SweepError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: not valid TOML ({exc})") from None
    if not data.get("grid"):
        raise SweepError(f"{path}: no [grid] with at least one parameter list")
    for key in data:
        if key not in ("grid", "fixed", "lift"):
            raise SweepError(f"{path}: {key} is not a sweep key (expected: grid, fixed, lift)")
    grid = data.get("grid", {})
    for name, values in grid.items():
        if not isinstance(values, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                   for v in values):
            raise SweepError(f'{path}: grid."{name}" must be a list of numbers')
    lift = data.get("lift", {})
    for key in lift:
        if key not in ("duration", "hoist_speed"):
            raise SweepError(f"{path}: lift.{key} is not a key (expected: duration, hoist_speed)")
    return grid, data.get("fixed", {}), lift


# ------------------------------------------------------------------------ one case
_WORKER_FMUS: dict = {}          # fmu path -> CraneFmu, one per process


def _worker_fmu(fmu_path):
    fmu = _WORKER_FMUS.get(str(fmu_path))
    if fmu is None:
        fmu = _WORKER_FMUS[str(fmu_path)] = CraneFmu(fmu_path, name=f"sweep-{os.getpid()}")
    return fmu


def worker_info() -> dict:
    """``{pid, loads, runs}`` of this process's cached FMUs (for tests and the bench)."""
    return {"pid": os.getpid(), "loads": len(_WORKER_FMUS),
            "runs": sum(f.runs for f in _WORKER_FMUS.values())}


class LiftTipped(FmuRunError):
    """The FMU stopped the lift because the crane tipped over: a result of the case."""


class _LiftWatch:
    """The recorder of a lift: smallest support load, any support lifted, the time the
    load left the ground; :meth:`done` once it has been clear for ``after_clear`` s."""

    def __init__(self, session, after_clear):
        self._read = session.reader(["stability.min_support_force", "load.on_ground"]
                                    + [f"S{i}.lifted" for i in range(4)])
        self.after_clear = after_clear
        self.smin, self.lifted, self.clear_at, self.time = math.inf, False, math.nan, 0.0

    def sample(self, time):
        smin, on_ground, *lifted = self._read()
        self.time = time
        self.smin = min(self.smin, smin)
        self.lifted = self.lifted or any(lifted)
        if math.isnan(self.clear_at) and not on_ground:
            self.clear_at = time

    def done(self) -> bool:
        return self.time >= self.clear_at + self.after_clear - 1e-9


def dynamic_lift(fmu, params: dict, duration=LIFT_DURATION, hoist_speed=HOIST_SPEED, h=STEP,
                 after_clear=AFTER_CLEAR):
    """Slack-rope lift (case 3) through ``fmu`` until the load has been clear of the ground
    for ``after_clear`` seconds, or ``duration`` seconds at most.

    Returns (min support load [N], any support lifted, time the load left the ground
    [s], nan if it never did).  Raises :class:`LiftTipped` when the FMU stops the lift
    because the crane tipped over (or cannot start it: no equilibrium to start from),
    :class:`FmuRunError` when it refuses a step for another reason.
    """
    ramp_end = HOIST_START + 0.02
    inputs = SignalInputs(fmu.session, {"hoist.speed_cmd": lambda t: float(
        np.interp(t, (0.0, HOIST_START, ramp_end), (0.0, 0.0, hoist_speed)))})
    grid = TimeGrid(0.0, h, int(round(duration / h)))
    what = f"case {params}: the TruckCrane FMU"
    try:
        fmu.initialize(dict(params, **{"load.lift_case": 3}))
    except FmuRefused as refused:
        raise LiftTipped(str(stopped_early(what, refused, grid)), refused.messages) from None
    watch = _LiftWatch(fmu.session, after_clear)
    try:
        drive(fmu.session, grid, watch, inputs, until=watch.done)
    except FmuRefused as refused:
        stopped = stopped_early(what, refused, grid)
        if any("tipped over" in m for m in refused.messages):
            raise LiftTipped(str(stopped), refused.messages) from None
        raise stopped from None
    return float(watch.smin), bool(watch.lifted), watch.clear_at


def evaluate_case(params: dict, fmu_path, lift_duration=LIFT_DURATION, hoist_speed=HOIST_SPEED) -> dict:
    """Static and dynamic results of one case (runs in a worker).

    ``statically_stable`` is 0 when the load mass exceeds the static tipping load; such a
    case is a result, not an error (its static loads are NaN when no equilibrium
    exists).  A lift that tips over during the dynamic check counts as lift-off with
    zero support load; ``load_clear_at`` is NaN when the load never left the ground.
    """
    p = dict(params, **{"load.lift_case": 1})
    resolved = resolve_parameters(p)
    mode = int(resolved["support.mode"])
    tipping = stability.tipping_load(p)
    stable = resolved["load.mass"] <= tipping
    try:
        support = stability.static_support_forces(p)
        radius = stability.working_radius(p)
    except EquilibriumError:
        support = np.full(4, math.nan)
        try:        # the hook's radius unloaded
            radius = stability.working_radius(dict(p, **{"load.mass": 0.0}))
        except EquilibriumError:
            radius = math.nan
    try:
        smin, lifted, clear_at = dynamic_lift(_worker_fmu(fmu_path), params, lift_duration, hoist_speed)
    except LiftTipped:                    # the FMU stopped the lift: the crane tipped over
        smin, lifted, clear_at = 0.0, True, math.nan
    row = {"radius": radius, "statically_stable": float(stable)}
    row.update({f"S{i}.static": float(support[i]) for i in range(4)})
    row.update(tipping_load=tipping, rated_load=stability.RATED_FRACTION[mode] * tipping,
               min_dynamic_support=smin, dynamic_lift_off=float(lifted), load_clear_at=clear_at)
    return row


# ------------------------------------------------------------------------ many cases
def run_sweep(cases, fmu_path, scheduler=None, n_workers=None, serial=False, progress=True,
              lift_duration=LIFT_DURATION, hoist_speed=HOIST_SPEED, info=None) -> list[dict]:
    """Evaluate ``cases`` (parameter dicts); rows in case order, parameters included.

    ``serial`` runs in this process; otherwise on a dask cluster at ``scheduler`` or
    an embedded ``LocalCluster(n_workers, threads_per_worker=1, processes=True)``.
    ``info``, a list, receives :func:`worker_info` of every worker afterwards.
    """
    from tqdm import tqdm

    fmu_path = str(fmu_path)
    bar = tqdm(total=len(cases), desc="sweep", unit="case", delay=1.0, disable=not progress,
               file=sys.stderr, leave=False)
    rows = [None] * len(cases)
    try:
        with DeferredInterrupt() as interrupt:
            if serial:
                for i, case in enumerate(cases):
                    rows[i] = evaluate_case(case, fmu_path, lift_duration, hoist_speed)
                    bar.update(1)
                    interrupt.check()                 # between cases
                if info is not None:
                    info.append(worker_info())
            else:
                _run_dask(cases, rows, fmu_path, scheduler, n_workers, bar, lift_duration, hoist_speed,
                          info, interrupt)
    except (KeyboardInterrupt, FmuRunError) as exc:
        done = [dict(case, **row) for case, row in zip(cases, rows) if row is not None]
        raise SweepStopped(done, len(cases), exc) from None
    finally:
        bar.close()
    return [dict(case, **row) for case, row in zip(cases, rows)]


def _run_dask(cases, rows, fmu_path, scheduler, n_workers, bar, lift_duration, hoist_speed, info,
              interrupt):
    from dask.distributed import Client, LocalCluster, wait

    cluster = None
    if scheduler is None:
        # workers stopped while they run a case log tracebacks of it: errors only
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "critical")
        try:
            with interrupt.held():      # the workers inherit SIGINT blocked
                # no dashboard; the scheduler's HTTP server (health routes) on a free port: on
                # its default 8787, taken by any other dask scheduler, it warns on stderr
                cluster = LocalCluster(n_workers=n_workers or os.cpu_count(), threads_per_worker=1,
                                       processes=True, dashboard_address=None,
                                       scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"})
        except Exception:
            if interrupt.pending:       # a worker stopped by the same Ctrl-C
                raise KeyboardInterrupt from None
            raise
        if interrupt.pending:           # Ctrl-C during the start: no case was run
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
            cluster.close(timeout=10)
            raise KeyboardInterrupt
    try:
        client = Client(cluster if cluster is not None else scheduler, timeout=10)
    except Exception as exc:        # unreachable or malformed address
        if cluster is not None:
            cluster.close(timeout=10)
        raise SweepError(f"--scheduler {scheduler!r}: cannot connect ({type(exc).__name__}: {exc})") from None
    try:
        futures = client.map(evaluate_case, cases, fmu_path=fmu_path, lift_duration=lift_duration,
                             hoist_speed=hoist_speed, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        pending = set(futures)
        while pending:         # waits of 0.2 s: a Ctrl-C is seen even while no case finishes
            try:
                done, pending = wait(pending, timeout=0.2, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = ()
            interrupt.check()
            for future in done:
                try:
                    rows[index[future.key]] = future.result()
                except Exception:
                    interrupt.check()       # a worker lost to the same Ctrl-C
                    raise
                bar.update(1)
        if info is not None:
            info.extend(client.run(worker_info).values())
    finally:
        if interrupt.pending:       # workers killed on the way out: no warnings about it
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
        client.close(timeout=10)
        if cluster is not None:
            cluster.close(timeout=10)


def table_array(rows: list[dict]) -> np.ndarray:
    names = list(rows[0])
    return np.array([tuple(float(r[n]) for n in names) for r in rows], dtype=[(n, float) for n in names])


#: unit and meaning of the result columns of a sweep table (the sidecar units file)
RESULT_UNITS = {
    "radius": ("m", "Working radius: slewing axis to the hanging load (unloaded hook when no equilibrium)"),
    "statically_stable": ("1", "1 if the load mass is at most the static tipping load"),
    **{f"S{i}.static": ("N", f"Static load on support S{i}, load hanging (nan: no equilibrium)") for i in range(4)},
    "tipping_load": ("kg", "Static tipping load (largest load mass held statically)"),
    "rated_load": ("kg", "Rated load: RATED_FRACTION of the tipping load (85 % outriggers, 75 % tyres)"),
    "min_dynamic_support": ("N", "Smallest support load during the slack-rope lift"),
    "dynamic_lift_off": ("1", "1 if a support lifted off during the lift"),
    "load_clear_at": ("s", "Time the load left the ground in the lift (nan: never)"),
}


#: what a sweep writes beside sweep.csv (and its units file): plots.plot_sweep's plots;
#: an earlier sweep's are removed when a sweep replaces it
SWEEP_FILES = ("tipping_load.png", "rated_load_chart.png", "min_dynamic_support.png")


def write_table(rows, path) -> CsvWriter:
    """``rows`` as the sweep table at ``path`` (atomically, with its units file); the
    closed writer (:meth:`~crane_cosim.results_csv.CsvWriter.replaced_note`)."""
    names = list(rows[0])
    units = {n: (PARAMETERS[n].unit, PARAMETERS[n].description) for n in names if n in PARAMETERS}
    units.update(RESULT_UNITS)
    with CsvWriter(path, names, units, replaces=SWEEP_FILES) as w:
        for r in rows:
            w.write([r[n] for n in names])
    return w


# ------------------------------------------------------------------------ command line
def add_arguments(p):
    p.add_argument("--grid", metavar="GRID.toml", help="grid file ([grid], [fixed], [lift]); "
                   "axis options below are added to it")
    p.add_argument("--boom-length", type=float, nargs="+", metavar="M", help="boom lengths [m]")
    p.add_argument("--luff-deg", type=float, nargs="+", metavar="DEG", help="luffing angles [deg] (set the radius)")
    p.add_argument("--slew-deg", type=float, nargs="+", metavar="DEG", help="slew angles [deg]")
    p.add_argument("--load-mass", type=float, nargs="+", metavar="KG", help="load masses [kg]")
    p.add_argument("--ground-stiffness", type=float, nargs="+", metavar="N/M", help="ground stiffness under a pad [N/m]")
    p.add_argument("--tyres", action="store_true", help="on tyres (support.mode 1) instead of outriggers")
    p.add_argument("--lift-duration", type=float, help=f"simulated time of the dynamic lift [s] (default {LIFT_DURATION:g})")
    p.add_argument("--scheduler", metavar="ADDRESS", help="dask scheduler of an existing cluster (tcp://host:8786)")
    p.add_argument("--workers", type=int, help="workers of the embedded LocalCluster (default: cores)")
    p.add_argument("--serial", action="store_true", help="no dask: run the cases in this process")
    p.add_argument("--out", default="out", help="output folder for sweep.csv and plots (default: ./out)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _cases_from_args(args):
    grid, fixed, lift = load_grid(args.grid) if args.grid else ({}, {}, {})
    for option, (name, scale) in AXES.items():
        values = getattr(args, option)
        if values:
            grid[name] = [v * scale for v in values]
    if args.tyres:
        fixed["support.mode"] = 1
    if not grid:
        # default chart: three boom lengths, five luffing angles, 3 t over the rear
        grid = {"boom.length_start": [8.0, 12.0, 16.0],
                "luff.angle_start": [math.radians(a) for a in (30, 40, 50, 60, 70)]}
    duration = args.lift_duration if args.lift_duration is not None else lift.get("duration", LIFT_DURATION)
    try:
        cases = grid_cases(grid, fixed)
    except ParameterError as exc:
        raise _option_error(args, exc) from None
    return cases, duration, lift.get("hoist_speed", HOIST_SPEED)


def _option_error(args, exc: ParameterError) -> Exception:
    """A parameter out of range that an axis option gave, named as the option and in its
    unit (``--luff-deg 100``), not as the SI parameter; anything else unchanged."""
    for option, (name, scale) in AXES.items():
        values = getattr(args, option)
        if name != exc.name or not values or exc.lo is None or exc.hi is None:
            continue
        bad = next((v for v in values if math.isclose(v * scale, float(exc.value), rel_tol=1e-12)), values[0])
        flag, unit = "--" + option.replace("_", "-"), AXIS_UNITS[option]
        return SweepError(f"{flag} {bad:g}: outside the allowed range [{exc.lo / scale:.6g}, {exc.hi / scale:.6g}] "
                          f"{unit} ({name}; see truck-crane params {name})")
    return exc


def _case_label(row) -> str:
    parts = []
    for name, (label, scale, unit) in {"boom.length_start": ("L", 1.0, "m"),
                                       "luff.angle_start": ("luff", 180 / math.pi, "deg"),
                                       "slew.angle_start": ("slew", 180 / math.pi, "deg"),
                                       "load.mass": ("load", 1e-3, "t")}.items():
        if name in row:
            parts.append(f"{label} {row[name] * scale:g} {unit}")
    return ", ".join(parts) + (f", radius {row['radius']:.2f} m" if math.isfinite(row["radius"]) else "")


def case_warnings(rows) -> list[str]:
    """One console line per case that is statically unstable, lifts a support or never lifts the load."""
    out = []
    for r in rows:
        mass = resolve_parameters({k: v for k, v in r.items() if k in PARAMETERS})["load.mass"]
        if not r["statically_stable"]:
            out.append(f"STATICALLY UNSTABLE: {_case_label(r)}: tipping load {r['tipping_load'] / 1e3:.3f} t "
                       f"< load {mass / 1e3:g} t")
        if math.isnan(r["load_clear_at"]):
            out.append(f"load never left the ground during the lift: {_case_label(r)}")
        elif r["dynamic_lift_off"]:
            out.append(f"support lift-off during the lift: {_case_label(r)}")
    return out


def main_sweep(args) -> int:
    cases, duration, speed = _cases_from_args(args)
    if not (duration > 0 and math.isfinite(duration)) or duration > 3600:
        raise SweepError(f"--lift-duration {duration!r}: must be in (0, 3600] s")
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers {args.workers}: must be at least 1")
    fmu = ensure_fmu(args.fmu, log=lambda m: print(m, file=sys.stderr))
    t0 = time.perf_counter()
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out}: a file, not a folder")
    csv_path = out / "sweep.csv"
    try:
        rows = run_sweep(cases, fmu, scheduler=args.scheduler, n_workers=args.workers, serial=args.serial,
                         progress=not args.no_progress, lift_duration=duration, hoist_speed=speed)
    except SweepStopped as stop:
        # the finished cases replace an earlier sweep (and its plots); none finished: it stays
        if stop.rows:
            note = write_table(stop.rows, csv_path).replaced_note()
            kept = f"{len(stop.rows)} of {stop.total} cases written to {csv_path}" + (f"; {note}" if note else "")
        else:
            kept = "no case finished" + (f"; the earlier {csv_path} kept" if csv_path.exists() else "")
        if isinstance(stop.cause, KeyboardInterrupt):
            print(f"interrupted: {kept}", file=sys.stderr)
            return 130
        print(f"error: {stop.cause} ({kept})", file=sys.stderr)
        return 1
    wall = time.perf_counter() - t0
    try:
        with DeferredInterrupt():           # the table whole, then a Ctrl-C may end the sweep
            writer = write_table(rows, csv_path)
        pngs = plot_sweep(table_array(rows), out)
    except KeyboardInterrupt:
        print(f"interrupted: {len(rows)} of {len(rows)} cases written to {csv_path} (the whole sweep), "
              "not all plots", file=sys.stderr)
        return 130
    print(f"sweep: {len(rows)} cases in {wall:.1f} s ({len(rows) / wall:.2f} cases/s)")
    for line in case_warnings(rows):
        print("  " + line)
    print(f"wrote {csv_path} and {len(pngs)} plots to {out}/")
    if writer.replaced_note():
        print(writer.replaced_note())
    return 0
