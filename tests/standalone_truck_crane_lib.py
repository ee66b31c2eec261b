"""Shared by tests/test_standalone_truck_crane_*.py and bench/bench_standalone_truck_crane.py:
both flavours of every FMU and SSP package built once per session, the TruckCrane
equivalence cases (shipped scenarios, random parameter/input sets), the driver runs
in subprocesses and the comparison of their records and outputs."""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from project_build import build_project

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
DRIVER = TESTS / "standalone_truck_crane_driver.py"
TOLERANCE = 1e-9
FLAVOURS = ("pythonfmu", "standalone")
INSTANCE = "equivalence"        # the driver's instance name in the cases suite


# ---- the build ---------------------------------------------------------------------------

def build_flavours(base: Path) -> dict:
    """The session's one build under ``base`` (tests/project_build.py):
    {"pythonfmu": folder, "standalone": folder}, each with the three FMUs and SSP packages."""
    done = build_project(base)
    return {"pythonfmu": done, "standalone": done / "standalone"}


@pytest.fixture(scope="session")
def flavour_dirs(tmp_path_factory):
    """{"pythonfmu" | "standalone": folder with TruckCrane.fmu, the helpers and the .ssp files}."""
    return build_flavours(tmp_path_factory.getbasetemp())


@pytest.fixture(scope="session")
def crane_fmus(flavour_dirs):
    """{"pythonfmu" | "standalone": TruckCrane.fmu}."""
    return {f: flavour_dirs[f] / "TruckCrane.fmu" for f in FLAVOURS}


# ---- cases -------------------------------------------------------------------------------

def scenario_cases():
    """The shipped scenarios (scenarios/*.toml) as driver cases: commands sampled at the
    start of every communication step, as truck_crane.api.run_scenario applies them (the
    values at t = 0 also set in initialization mode, where run_scenario reads its first row)."""
    from crane_cosim.scenario_files import load_scenario
    out = []
    for path in sorted((ROOT / "scenarios").glob("*.toml")):
        sc = load_scenario(path)
        h = float(sc.output_interval)
        n = int(round(sc.duration / h))
        profiles = {k: (p if callable(p) else (lambda t, c=float(p): c)) for k, p in sc.commands.items()}
        steps = [[h, {k: float(p(k_ * h)) for k, p in profiles.items()}] for k_ in range(n)]
        out.append({"name": f"scenario:{path.stem}", "parameters": dict(sc.parameters, **steps[0][1]),
                    "steps": steps})
    return out


#: command inputs and the range their random values are drawn from
INPUT_RANGES = {"slew.speed_cmd": (-0.2, 0.2), "slew.torque": (-6e4, 6e4), "luff.speed_cmd": (-0.06, 0.06),
                "luff.cylinder_force": (0.0, 8e5), "luff.torque": (-3e4, 3e4), "hoist.speed_cmd": (-0.6, 0.6),
                "telescope.speed_cmd": (-0.4, 0.4), "telescope.force": (-4e4, 4e4),
                "travel.speed_cmd_x": (-1.0, 1.0), "travel.speed_cmd_y": (-0.5, 0.5),
                "travel.force_x": (-2e4, 2e4), "travel.force_y": (-1e4, 1e4), "wind.speed": (0.0, 25.0)}
#: physical parameters scattered by a factor exp(U(-s, s)) around their AD-16 value
SCATTERED = {"ground.stiffness": 1.0, "tyre.stiffness": 0.7, "outrigger.stiffness": 0.7, "hoist.rope_EA": 0.7,
             "boom.EI_vertical": 0.5, "boom.EI_horizontal": 0.5, "bearing.stiffness": 0.5,
             "drive.time_constant": 1.0, "load.hook_mass": 0.5, "counterweight.mass": 0.3,
             "hoist.damping_ratio": 0.7, "boom.damping_ratio": 0.7, "ground.damping": 1.0,
             "luff.cylinder_damping": 0.7, "slew.max_accel": 1.0, "hoist.max_accel": 1.0,
             "telescope.max_accel": 1.0, "load.ground_stiffness": 1.0, "ground.allowable_pressure": 1.0}


def _clip(name, value):
    from truck_crane.parameters import PARAMETERS
    p = PARAMETERS[name]
    return float(min(max(value, p.min), p.max))


def random_case(rng, k):
    """A random parameter set (support, drive and hoist modes, lift cases; 4 % with one
    parameter outside its range or an inconsistent combination) and 0.5-2 s of random
    input steps within INPUT_RANGES at a random communication step."""
    from truck_crane.parameters import PARAMETERS
    p = {"support.mode": int(rng.integers(2)), "hoist.mode": int(rng.integers(3)),
         "load.lift_case": int(rng.integers(1, 5))}
    if p["hoist.mode"] == 0 and rng.random() < 0.9:      # mostly consistent: rigid rope, cases 1 and 4
        p["load.lift_case"] = int(rng.choice([1, 4]))
    for drive in ("luff.mode", "slew.mode", "telescope.mode", "travel.mode"):
        p[drive] = int(rng.random() < 0.3)
    p["load.mass"] = float(rng.uniform(0.0, 6000.0) if rng.random() < 0.9 else rng.uniform(6000.0, 20000.0))
    p["luff.angle_start"] = float(rng.uniform(0.15, 1.3))
    p["boom.length_start"] = float(rng.uniform(8.0, 18.0))
    p["slew.angle_start"] = float(rng.uniform(-math.pi, math.pi))
    p["hoist.rope_length_start"] = float(rng.uniform(1.0, 6.0))
    p["wind.direction"] = float(rng.uniform(-math.pi, math.pi))
    p["load.initial_rope_force"] = float(rng.uniform(0.0, 1.0) * (p["load.mass"] + 150.0) * 9.81)
    p["hoist.initial_slack"] = float(rng.uniform(0.0, 0.3))
    p["load.ground_level"] = float(rng.choice([0.0, -50.0, rng.uniform(-2.0, 0.5)]))
    for name, spread in SCATTERED.items():
        if rng.random() < 0.3:
            p[name] = _clip(name, PARAMETERS[name].value * math.exp(rng.uniform(-spread, spread)))
    r = rng.random()
    if r < 0.025:                                        # one parameter outside its declared range
        name = str(rng.choice([n for n, q in PARAMETERS.items() if q.type == "Real"]))
        q = PARAMETERS[name]
        p[name] = float(q.max + abs(q.max) * 0.5 + 1.0 if rng.random() < 0.5 else q.min - abs(q.min) * 0.5 - 1.0)
    elif r < 0.04:                                       # inside its range, not with the others
        p["boom.length_start"] = float(rng.uniform(18.5, 25.0))
    h = float(rng.choice([0.005, 0.01, 0.02, 0.05]))
    n = max(1, int(round(float(rng.uniform(0.5, 2.0)) / h)))
    changes = {0} | {int(rng.integers(n)) for _ in range(int(rng.integers(1, 4)))}
    steps = []
    for i in range(n):
        inputs = {}
        if i in changes:
            for name in rng.choice(list(INPUT_RANGES), size=int(rng.integers(1, 5)), replace=False):
                lo, hi = INPUT_RANGES[name]
                inputs[str(name)] = float(rng.uniform(lo, hi))
            if p["hoist.mode"] == 1 and rng.random() < 0.3:   # force mode: a rope force about the weight
                inputs["hoist.force"] = float(rng.uniform(0.5, 1.5) * (p["load.mass"] + 150.0) * 9.81)
        steps.append([h, inputs])
    return {"name": f"random{k}", "parameters": p, "steps": steps}


def random_cases(n, seed=20261224):
    rng = np.random.default_rng(seed)
    return [random_case(rng, k) for k in range(n)]


# ---- running both flavours --------------------------------------------------------------

def records(stdout: str) -> list:
    """The driver's records, checked to be complete (its last one is {"case": "end"})."""
    out = [json.loads(line) for line in stdout.splitlines() if line.startswith("{")]
    assert out and out[-1] == {"case": "end"}, "the driver stopped before its last case"
    return out[:-1]


def drive_both(fmus: dict, suite: str, *args, cwd, timeout=600):
    """{flavour: records} of one driver suite, the flavours side by side in subprocesses
    (a crash fails here), and "stderr": {flavour: what the driver wrote there}.
    ``args``: strings, or a dict {flavour: argument}."""
    procs = {}
    for f in FLAVOURS:
        argv = [a[f] if isinstance(a, dict) else a for a in args]
        procs[f] = subprocess.Popen([sys.executable, str(DRIVER), suite, str(fmus[f]), *map(str, argv)],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd)
    out = {"stderr": {}}
    for f, proc in procs.items():
        stdout, stderr = proc.communicate(timeout=timeout)
        assert proc.returncode == 0, f"{f} driver {suite} crashed (rc {proc.returncode}):\n{stderr[-3000:]}"
        out[f] = records(stdout)
        out["stderr"][f] = stderr
    assert [r["case"] for r in out["pythonfmu"]] == [r["case"] for r in out["standalone"]]
    return out


def run_cases(fmus: dict, cases: list, cwd: Path):
    """Both flavours through the driver's cases suite: ({flavour: records}, {flavour: outputs}),
    outputs[flavour][i] the rows (signals.OUTPUTS order, NaN where a get failed) of case i."""
    cwd = Path(cwd)
    path = cwd / "cases.json"
    path.write_text(json.dumps(cases))
    npz = {f: cwd / f"{f}_outputs.npz" for f in FLAVOURS}
    recs = drive_both(fmus, "cases", path, npz, cwd=cwd)
    outputs = {}
    for f in FLAVOURS:
        with np.load(npz[f]) as data:
            outputs[f] = [data[f"case{i}"] for i in range(len(cases))]
    return recs, outputs


# ---- comparing ---------------------------------------------------------------------------

def effective_status(call) -> int:
    """The status a pythonfmu-flavour call stands for in the standalone flavour:
    tests/standalone_fixtures.effective_status for errors (pythonfmu answers fmi2OK
    whatever the slave logged, fmi2Discard for every refused step: an error logged
    means fmi2Error, a step the model could not do stays fmi2Discard). A warning the
    crane logs in a step or at initialization (an end stop engaged, a tiny sub-step)
    leaves both flavours' status at fmi2OK: the layer's hooks have no warning result."""
    from standalone_fixtures import effective_status as helper_rule
    fname, status, messages = call
    return helper_rule([fname, status, [m for m in messages if m[0] != 1]])


def text(message: str, instance: str) -> str:
    """A message without its instance-name prefix."""
    prefix = f"{instance}: "
    return message[len(prefix):] if message.startswith(prefix) else message


def as_the_layer_logs(message: str) -> str:
    """A message as the standalone layer hands it to a logger (fmi2/fmu_text.c,
    text_escape_for_log): '%' doubled, control characters as '?'. pythonfmu passes the
    Python slave's text on as it is (scipy's messages hold a newline)."""
    return "".join("?" if ord(c) < 0x20 or c == "\x7f" else c for c in message.replace("%", "%%"))


#: the warning of truck_crane.substep.warn_if_tiny: Python's logging module writes it (in
#: the pythonfmu flavour: to the host process's stderr), the standalone flavour's C start
#: hands it to the host's logger
SUB_STEP_WARNING = re.compile(r"\S.* forces an RK4 sub-step of .* the run will be slow$")


def sub_step_warnings(recs) -> list:
    """The standalone flavour's sub-step warnings (without the prefix), in order."""
    return [text(m, INSTANCE) for r in recs for c in r["calls"] for s, m in c[2]
            if s == 1 and SUB_STEP_WARNING.match(text(m, INSTANCE))]


def logged_sub_step_warnings(stderr: str) -> list:
    """The sub-step warnings Python's logging wrote on a pythonfmu driver's stderr."""
    return [line for line in stderr.splitlines() if SUB_STEP_WARNING.match(line)]


def significant(messages, instance, flavour):
    """Messages of status >= fmi2Warning, without the prefix (pythonfmu's as the layer
    would log them; the standalone's without the sub-step warning, which pythonfmu's
    flavour writes on stderr: compared there). Status-OK lines are information that
    differs by design (which kernel runs, the shim's fast-path count)."""
    out = [[s, text(m, instance)] for s, m in messages if s >= 1]
    if flavour == "pythonfmu":
        return [[s, as_the_layer_logs(m)] for s, m in out]
    return [[s, m] for s, m in out if not (s == 1 and SUB_STEP_WARNING.match(m))]


def compare_calls(py, sa, instance):
    """Differences between the flavours' calls of one case record ([] if none): the same
    functions, the effective status of pythonfmu's equal to the standalone's, the same
    warning and error messages."""
    cp, cs = py["calls"], sa["calls"]
    if [c[0] for c in cp] != [c[0] for c in cs]:
        return [f"{py['case']}: calls {[c[0] for c in cp]} != {[c[0] for c in cs]}"]
    out = []
    for p, s in zip(cp, cs):
        if effective_status(p) != s[1] or significant(p[2], instance, "pythonfmu") != significant(
                s[2], instance, "standalone"):
            out.append(f"{py['case']}: {p[0]}: pythonfmu {p[1]} {p[2]} / standalone {s[1]} {s[2]}")
    return out


#: terms of the energy balance T + V + D - I that share one scale, as the components of
#: a vector do (energy.input stays at round-off in a run without drive work: 1e-9 J);
#: energy.potential, measured from z = 0, is a large constant beside them
ENERGY_EXCHANGED = ("energy.kinetic", "energy.dissipated", "energy.input")


#: a start the statics refuse: the load below the ground (the rope length's ParameterError,
#: judged from the equilibrium) or no equilibrium found
REFUSED_START = re.compile(r"initialization failed: (EquilibriumError|ParameterError): ")


def start_refusal(record):
    """The exception class of the start the record's fmi2ExitInitializationMode refused in
    the statics, or None."""
    for fname, _, messages in record["calls"]:
        if fname == "fmi2ExitInitializationMode":
            hits = [REFUSED_START.search(m) for s, m in messages if s == 3]
            if hits and hits[0]:
                return hits[0].group(1)
    return None


def reference_starts(parameters: dict, ulps: int = 4) -> set:
    """The Python reference's outcomes ("ok" or the exception's class) of the start with
    every Real parameter given moved by -ulps .. ulps units in its last place (within
    its range). Where Newton stalls (a load pressed into the ground, a crane on the edge
    of tipping) the statics' fallback reaches an equilibrium or not by round-off: its
    first step already differs in the last bits between numpy's LAPACK and the C's LU."""
    from truck_crane.parameters import PARAMETERS
    from truck_crane.simulator import CraneSimulator
    out = set()
    for k in range(-ulps, ulps + 1):
        moved = {}
        for name, value in parameters.items():
            p = PARAMETERS.get(name)
            if p is not None and p.type == "Real" and isinstance(value, float) and math.isfinite(value):
                x = value
                for _ in range(abs(k)):
                    x = float(np.nextafter(x, math.inf if k > 0 else -math.inf))
                value = x if p.min <= x <= p.max else value
            moved[name] = value
        try:
            CraneSimulator(moved).initialize(0.0)
            out.add("ok")
        except Exception as exc:            # the refusal is what is asked for
            out.add(type(exc).__name__)
    return out


def round_off_refusal(py, sa, parameters) -> bool:
    """True if both flavours refused the start in the statics, with other messages, the
    same statuses, and the standalone's refusal is one the Python reference gives within
    a few ulp of the parameters (reference_starts)."""
    a, b = start_refusal(py), start_refusal(sa)
    if a is None or b is None:
        return False
    if [c[0] for c in py["calls"]] != [c[0] for c in sa["calls"]]:
        return False
    if [effective_status(c) for c in py["calls"]] != [c[1] for c in sa["calls"]]:
        return False
    return b in reference_starts(parameters)


def case_mismatches(cases, recs):
    """(differences of calls, names of the cases whose only difference is a refused start
    that is round-off in the reference: round_off_refusal)."""
    out, round_off = [], []
    for case, py, sa in zip(cases, recs["pythonfmu"], recs["standalone"]):
        differences = compare_calls(py, sa, INSTANCE)
        if differences and round_off_refusal(py, sa, case.get("parameters", {})):
            round_off.append(case["name"])
        else:
            out += differences
    return out, round_off


def scales(rows: np.ndarray) -> np.ndarray:
    """Each output's scale over one run: tests/test_native_sim.scales (the largest
    magnitude of the quantity it is a component of; 1 where it stays 0), and one scale
    for the exchanged energies (ENERGY_EXCHANGED)."""
    from test_native_sim import scales as quantity_scales
    from truck_crane.signals import OUTPUTS
    s = quantity_scales(np.where(np.isfinite(rows), rows, 0.0))
    idx = [i for i, o in enumerate(OUTPUTS) if o.name in ENERGY_EXCHANGED]
    s[idx] = s[idx].max()
    return s


def deviations(py_rows: list, sa_rows: list):
    """(worst deviation over scale per output, rows compared, rows whose NaN pattern differs)."""
    from truck_crane.signals import OUTPUTS
    worst = np.zeros(len(OUTPUTS))
    compared = nan_differ = 0
    for a, b in zip(py_rows, sa_rows):
        if a.shape != b.shape:
            nan_differ += max(len(a), len(b))
            continue
        nan_differ += int(np.sum(np.isnan(a).any(axis=1) != np.isnan(b).any(axis=1)))
        if not len(a):
            continue
        s = scales(a)
        d = np.where(np.isfinite(a) & np.isfinite(b), np.abs(a - b), np.where(np.isnan(a) == np.isnan(b), 0.0,
                                                                             np.inf)) / s
        worst = np.maximum(worst, d.max(axis=0))
        compared += len(a)
    return worst, compared, nan_differ


def run_twins(fmu, cases: list, cwd: Path, seeds=range(8)) -> list:
    """The standalone runs of ``cases`` with their start positions moved by -2 .. 2 ulp
    (the driver's perturb_start), once per seed, in one subprocess: [[rows of case i]
    per seed]. How far such a move carries varies over orders of magnitude from seed
    to seed (a few seeds can miss the sensitive direction): eight of them."""
    cwd = Path(cwd)
    seeds = list(seeds)
    path, npz = cwd / "twins.json", cwd / "twins.npz"
    twins = [dict(c, perturb_start=1000003 * s + k) for s in seeds for k, c in enumerate(cases)]
    path.write_text(json.dumps(twins))
    proc = subprocess.run([sys.executable, str(DRIVER), "cases", str(fmu), str(path), str(npz)],
                          capture_output=True, text=True, cwd=cwd, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert len(records(proc.stdout)) == len(twins)
    with np.load(npz) as data:
        return [[data[f"case{j * len(cases) + i}"] for i in range(len(cases))] for j in range(len(seeds))]


def judge_outputs(fmu, cases: list, outputs: dict, cwd: Path, twin_factor: float):
    """(worst deviation over scale per output, [(case, flavour deviation, twin deviation)]
    for the cases over TOLERANCE, those of them whose flavour deviation is beyond
    ``twin_factor`` x their twins'). The twins (run_twins) run for the cases over
    TOLERANCE only: how far round-off in the start carries in that run."""
    worst, _, nan_differ = deviations(outputs["pythonfmu"], outputs["standalone"])
    assert nan_differ == 0, f"{nan_differ} rows where one flavour's outputs are NaN (a get failed)"
    devs = [deviations([outputs["pythonfmu"][i]], [outputs["standalone"][i]])[0].max() for i in range(len(cases))]
    over_idx = [i for i, d in enumerate(devs) if d > TOLERANCE]
    twins = run_twins(fmu, [cases[i] for i in over_idx], cwd) if over_idx else []
    over = []
    for k, i in enumerate(over_idx):
        twin = max(deviations([outputs["standalone"][i]], [t[k]])[0].max() for t in twins)
        over.append((cases[i]["name"], float(devs[i]), float(twin)))
    return worst, over, [o for o in over if o[1] > twin_factor * o[2]]


FAMILIES = (("q", lambda n: n.startswith("q[")), ("qd", lambda n: n.startswith("qd[")),
            ("support forces / pressures", lambda n: n[:1] == "S" or n.startswith("stability.")
             or n.startswith("ground.")),
            ("rope / load", lambda n: n.startswith(("rope.", "load.", "hoist."))),
            ("boom / bearing", lambda n: n.startswith(("boom.", "bearing."))),
            ("drives", lambda n: n.startswith(("luff.", "slew.", "telescope.", "drive."))),
            ("energy", lambda n: n.startswith("energy.")))


def family_table(worst: np.ndarray) -> list:
    """[(family, worst deviation over scale, its signal)] for the output families."""
    from truck_crane.signals import OUTPUTS
    names = [s.name for s in OUTPUTS]
    out = []
    for family, member in FAMILIES:
        idx = [i for i, n in enumerate(names) if member(n)]
        j = max(idx, key=lambda i: worst[i])
        out.append((family, float(worst[j]), names[j]))
    return out
