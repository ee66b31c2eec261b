"""The standalone (C) and pythonfmu flavours of the helper FMUs give the same statuses,
the same messages and the same outputs: the scenarios of their tests and SSP packages
plus 1,000 random parameter/input sets per FMU, each flavour driven through fmpy's
FMU2Slave in its own subprocess (tests/standalone_driver.py).

Statuses: where the Python slave logs an error and pythonfmu answers fmi2OK (or
fmi2Discard for a refused step), the standalone flavour answers fmi2Error, the
standard's status (standalone_fixtures.effective_status); the messages are the same
text. Outputs: within 1e-9 of each signal's scale (its largest magnitude over all
cases of the Python flavour).
"""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from crane_cosim.ssp_packages import SOURCES, _read_entries
from crane_fmi.tables import crane_controller, luff_hydraulics
from standalone_fixtures import DRIVER, compare_calls, flavours, records  # noqa: F401  (fixture)

RANDOM_CASES = 1000
TOLERANCE = 1e-9


def _log_uniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _outside(rng, v):
    """A value beyond one of the variable's bounds."""
    if v.max is not None and (v.min is None or rng.random() < 0.5):
        return float(v.max) + abs(float(v.max)) * rng.choice([1e-6, 0.5, 10.0]) + 1e-9
    return float(v.min) - abs(float(v.min)) * rng.choice([1e-6, 0.5, 10.0]) - 1e-9


# ---- LuffHydraulics ---------------------------------------------------------------------

def _luff_parameter(rng, v):
    lo, hi, start = float(v.min), float(v.max), float(v.start)
    if v.name == "solver.max_substep":        # the Python flavour's run time: >= 0.2 ms sub-steps
        lo, hi = 2e-4, 0.02
    r = rng.random()
    if r < 0.07:                              # anywhere in the declared range (inconsistent sets too)
        return _log_uniform(rng, max(lo, 1e-16), hi) if lo > 0 or v.name.endswith("leakage_conductance") \
            else float(rng.uniform(lo, hi))
    if v.name == "cylinder.initial_force":    # up to about the counterbalance setting (a pull opens it)
        return float(rng.uniform(-3e4, 4.5e5))
    if v.name == "valve.overlap":
        return float(rng.uniform(0.0, 0.3))
    if start == 0.0:
        return float(rng.uniform(lo, min(hi, 1.0)))
    spread = 0.1 if v.name in ("pump.pressure_setting", "relief.pressure", "counterbalance.setting",
                               "ambient.pressure") else \
        0.3 if v.name in ("tank.pressure", "cylinder.bore_diameter", "cylinder.rod_diameter") else 1.0
    return float(min(max(start * math.exp(rng.uniform(-spread, spread)), lo), hi))


#: a stiff valve on small chambers with long sub-steps: the pressure iteration fails
STIFF = {"chamber.dead_volume_a": (1e-6, 1e-4), "chamber.dead_volume_b": (1e-6, 1e-4), "line.volume_a": (1e-6, 1e-4),
         "valve.max_area": (1e-3, 1e-2), "solver.max_substep": (0.01, 0.05), "valve.transition_pressure": (1.0, 1e4)}


def luff_random_case(rng, k):
    table = luff_hydraulics.TABLE
    params = {}
    for v in table:
        if v.causality == "parameter" and rng.random() < 0.5:
            params[v.name] = _luff_parameter(rng, v)
    stroke = params.get("cylinder.stroke", table["cylinder.stroke"].start)
    if rng.random() < 0.9:                    # mostly a cylinder that fits: closed = stroke + dead length
        dead = params.get("cylinder.min_dead_length", table["cylinder.min_dead_length"].start)
        params["cylinder.retracted_length"] = min(stroke + dead + float(rng.uniform(0.0, 0.5)), 20.0)
    if rng.random() < 0.03:
        v = table[int(rng.choice([i for i, v in enumerate(table) if v.causality == "parameter"]))]
        params[v.name] = _outside(rng, v)
    stiff = rng.random() < 0.05
    if stiff:
        params.update({n: _log_uniform(rng, lo, hi) for n, (lo, hi) in STIFF.items()})
    retracted = params.get("cylinder.retracted_length", table["cylinder.retracted_length"].start)
    steps = []
    for _ in range(int(rng.integers(3, 7))):
        wide = rng.random() < 0.1
        inputs = {"cylinder.position": float(retracted + stroke * rng.uniform(-0.1, 1.1)),
                  "cylinder.velocity": float(rng.uniform(-0.2, 0.2)),
                  "valve.command": float(rng.uniform(-1.5, 1.5) if wide else rng.uniform(-1.0, 1.0))}
        if rng.random() < 0.1:
            inputs["fault.line_break"] = float(rng.uniform(-0.2, 1.2))
        steps.append([float(rng.choice([0.05, 0.1]) if stiff else rng.choice([1e-4, 1e-3, 4e-3, 0.01, 0.02])),
                      inputs])
    return {"name": f"random{k}", "parameters": params, "steps": steps}


#: the AD-16's cylinder at 50 deg with 3 t, as luff_hydraulics.ssp (docs/ssp.md; the set
#: itself is computed from the crane's statics when the package is built)
HELD = {"cylinder.initial_force": 1.88e5, "cylinder.position": 5.19}


def _luffing(held, pieces, h=0.01):
    """Steps that move the cylinder as ``[(duration, command, velocity, line break)]``."""
    position, steps = held["cylinder.position"], []
    for duration, command, velocity, line_break in pieces:
        for _ in range(int(round(duration / h))):
            position += velocity * h
            steps.append([h, {"valve.command": command, "cylinder.velocity": velocity,
                              "cylinder.position": position, "fault.line_break": line_break}])
    return steps


def luff_scenarios():
    """tests/test_fmi_luff_hydraulics.py's runs, luffing up and down, a line break, both
    stroke ends (cushions) and a chamber pulled below the vapour pressure."""
    out = []
    for h, stop in ((1e-4, 0.05), (1e-2, 5.0), (0.1, 5.0)):
        out.append({"name": f"hold_h{h}", "parameters": {"cylinder.initial_force": 1.5e5, "cylinder.position": 5.0},
                    "steps": [[h, {}]] * int(round(stop / h))})
    for command, sign in ((0.6, 1.0), (-0.6, -1.0)):
        out.append({"name": f"open_{command}", "parameters": {
            "valve.command": command, "cylinder.velocity": 0.02 * sign, "cylinder.initial_force": 1e5},
            "steps": [[1e-3, {}]] * 1000})
    out.append({"name": "luffing", "parameters": HELD,
                "steps": _luffing(HELD, [(0.5, 0.0, 0.0, 0.0), (1.3, 0.5, 0.02, 0.0), (1.2, -0.4, -0.015, 0.0)])})
    out.append({"name": "line_break", "parameters": HELD,
                "steps": _luffing(HELD, [(0.5, 0.3, 0.01, 0.0), (1.0, 0.0, 0.0, 1.0), (0.5, -0.5, -0.01, 1.0)])})
    ends = dict(HELD, **{"cylinder.position": 3.338 + 0.1})
    out.append({"name": "stroke_ends", "parameters": ends,
                "steps": _luffing(ends, [(1.0, -1.0, -0.1, 0.0), (3.0, 1.0, 1.0, 0.0)])})
    out.append({"name": "pulled_out", "parameters": HELD, "steps": _luffing(HELD, [(0.5, 0.0, 0.05, 0.0)], h=1e-3)})
    return out


# ---- CraneController --------------------------------------------------------------------

PROFILE_VALUES = {"luff": (-0.2, 1.2), "slew": (-0.2, 0.2), "hoist": (-1.0, 1.0), "telescope": (-0.5, 0.5)}


def controller_random_case(rng, k):
    params = {}
    for command, (lo, hi) in PROFILE_VALUES.items():
        times = rng.uniform(0.0, 2.0, 4)
        if rng.random() > 0.03:
            times.sort()
        for i in range(4):
            params[f"{command}.profile_t{i + 1}"] = float(times[i])
            params[f"{command}.profile_v{i + 1}"] = float(rng.uniform(lo, hi))
    params.update({
        "luff.output_mode": int(rng.choice([1, 2])), "luff.kp": float(rng.uniform(0, 20)),
        "luff.ki": float(rng.uniform(0, 10)), "luff.max_speed": _log_uniform(rng, 1e-3, 1.0),
        "slew.kp": float(rng.uniform(0, 5)), "slew.max_acceleration": _log_uniform(rng, 1e-3, 1.0),
        "limiter.enabled": bool(rng.random() < 0.8), "limiter.threshold_fraction": float(rng.uniform(0, 0.4)),
        "limiter.ramp_time": _log_uniform(rng, 0.01, 2.0), "limiter.dynamic_allowance": float(rng.uniform(0, 0.3)),
        "limiter.release_margin": float(rng.uniform(0, 0.3)),
        "limiter.release_filter_time": _log_uniform(rng, 0.01, 10.0),
        "limiter.support_mode": int(rng.integers(2)), "limiter.warning_level": float(rng.uniform(0.5, 1.0)),
        "limiter.cutoff_level": float(rng.uniform(0.8, 1.3)), "limiter.cutoff_hysteresis": float(rng.uniform(0, 0.2)),
        "limiter.slowdown": 1.0 if rng.random() < 0.5 else _log_uniform(rng, 0.01, 1.0),
        "limiter.load_filter_time": _log_uniform(rng, 0.01, 2.0), "limiter.hook_mass": float(rng.uniform(0, 500)),
        "limiter.gravity": float(rng.uniform(9.0, 10.5)), "limiter.stability_guard": bool(rng.random() < 0.7)})
    if rng.random() < 0.03:
        table = crane_controller.TABLE
        v = table[int(rng.choice([i for i, v in enumerate(table) if v.causality == "parameter"
                                  and v.type != "Boolean"]))]
        params[v.name] = int(_outside(rng, v)) if v.type == "Integer" else _outside(rng, v)
    steps = []
    base = rng.uniform(0.0, 2e5, 4)
    for _ in range(10):
        supports = base * rng.uniform(0.5, 1.5, 4)
        if rng.random() < 0.15:
            supports[int(rng.integers(4))] = float(rng.uniform(-1e4, 2e3))
        if rng.random() < 0.03:
            supports[:] = 0.0
        inputs = {"luff.angle": float(rng.uniform(-0.3, 1.3)), "slew.rate": float(rng.uniform(-0.3, 0.3))}
        inputs.update({f"S{i}.force": float(supports[i]) for i in range(4)})
        inputs.update(_rated_capacity_inputs(rng, params, inputs["luff.angle"]))
        steps.append([float(rng.choice([1e-3, 0.01, 0.05, 0.2])), inputs])
    start = 0.0 if rng.random() < 0.7 else float(rng.uniform(0.0, 1.0))
    return {"name": f"random{k}", "parameters": params, "start": start, "steps": steps}


def _rated_capacity_inputs(rng, params, luff_angle):
    """Slew angle, boom length and a rope force at a utilization of 0 to 1.5 of the chart
    (beyond its grid at times, and now and then a negative or a zero force)."""
    from crane_parts import rated_capacity
    slew = float(rng.uniform(-7.0, 7.0) if rng.random() < 0.9 else rng.uniform(-100.0, 100.0))
    length = float(rng.uniform(6.0, 20.0))
    rated = rated_capacity.rated_load(int(params["limiter.support_mode"]) % 2, length, luff_angle, slew)
    force = (rated * rng.uniform(0.0, 1.5) + params["limiter.hook_mass"]) * params["limiter.gravity"]
    if rng.random() < 0.05:
        force = float(rng.choice([0.0, -1e4]))
    return {"slew.angle": slew, "boom.length": length, "rope.force": float(force)}


HOIST_UP = {f"hoist.profile_v{k}": 0.5 for k in range(1, 5)}


def controller_scenarios():
    """tests/test_fmi_crane_controller.py's runs and the controller sets of the SSP packages."""
    out = []
    for weak in (0.5e4, 2.0e4):
        out.append({"name": f"limiter_weak_{weak}", "parameters": dict(HOIST_UP, **{
            "S0.force": 1e5, "S1.force": 1e5, "S2.force": 1e5, "S3.force": weak,
            "limiter.threshold_fraction": 0.1, "limiter.ramp_time": 0.5}), "steps": [[0.01, {}]] * 200})
    out.append({"name": "limiter_disabled", "parameters": dict(HOIST_UP, **{
        "S0.force": 1e5, "S1.force": 1e5, "S2.force": 1e5, "S3.force": 0.0, "limiter.enabled": False}),
        "steps": [[0.01, {}]] * 100})
    reference = {"luff.profile_t1": 1.0, "luff.profile_t2": 1.0, "luff.profile_t3": 2.0, "luff.profile_t4": 3.0,
                 "luff.profile_v1": 0.3, "luff.profile_v2": 0.5, "luff.profile_v3": 0.5, "luff.profile_v4": 0.5}
    for mode in (1, 2):
        out.append({"name": f"pi_mode{mode}", "parameters": dict(reference, **{
            "luff.output_mode": mode, "luff.kp": 2.0, "luff.ki": 4.0}), "steps": [[0.01, {}]] * 3000,
            "plant": {"tau": 0.5, "gain": 1.0 if mode == 1 else 10.0, "theta0": 0.2, "theta": 0.3,
                      "input": "luff.angle", "output": "valve.command" if mode == 1 else "luff.speed_cmd"}})
    for system, name in (("luff_hydraulics", "controller_hold"), ("luff_hydraulics", "controller_luff_profile"),
                         ("load_limiter", "controller_limiter_on"), ("load_limiter", "controller_limiter_off"),
                         ("tyres", "controller")):
        _, entries = _read_entries(SOURCES / system / f"{name}.ssv")
        steps = []
        for k in range(600):       # a crane whose boom follows slowly and whose supports dip
            t = 0.01 * k
            dip = 1.0 - 0.9 * math.exp(-((t - 3.0) / 0.8) ** 2)
            # and whose rope force climbs through the rated load of the chart and back
            steps.append([0.01, {"luff.angle": 0.6 + 0.1 * math.sin(0.5 * t), "slew.rate": 0.02 * math.sin(t),
                                 "S0.force": 9e4 * dip, "S1.force": 1.1e5, "S2.force": 1.2e5, "S3.force": 8e4,
                                 "slew.angle": 0.3 * math.sin(0.4 * t), "boom.length": 12.0 + t,
                                 "rope.force": 6e4 * (1.0 + math.sin(0.6 * t))}])
        out.append({"name": f"ssp_{system}_{name}", "parameters": {e[0]: e[2] for e in entries}, "steps": steps})
    return out


# ---- the comparison ---------------------------------------------------------------------

def run_both(flavours, name, cases, tmp_path):
    """{flavour: records} from two driver subprocesses run side by side."""
    path = tmp_path / f"{name}_cases.json"
    path.write_text(json.dumps(cases))
    procs = {f: subprocess.Popen([sys.executable, str(DRIVER), "cases", str(flavours[f][name]), str(path)],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
             for f in ("pythonfmu", "standalone")}
    out = {}
    for flavour, proc in procs.items():
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"{flavour} {name} driver crashed (rc {proc.returncode}): {stderr[-3000:]}"
        out[flavour] = records(stdout)
        assert len(out[flavour]) == len(cases), f"{flavour}: {len(out[flavour])} of {len(cases)} cases"
    return out


def deviations(py_records, sa_records):
    """(worst deviation over scale per output, mismatched None outputs)."""
    rows = [(p, s) for pr, sr in zip(py_records, sa_records) for p, s in zip(pr["outputs"], sr["outputs"])]
    missing = [i for i, (p, s) in enumerate(rows) if (p is None) != (s is None)]
    both = [(p, s) for p, s in rows if p is not None and s is not None]
    py = np.array([p for p, _ in both], dtype=float)
    sa = np.array([s for _, s in both], dtype=float)
    scale = np.nanmax(np.where(np.isfinite(py), np.abs(py), np.nan), axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    nonfinite_differ = int(np.sum(np.isfinite(py) != np.isfinite(sa)))
    diff = np.where(np.isfinite(py) & np.isfinite(sa), np.abs(py - sa), 0.0) / scale
    return diff.max(axis=0), missing, nonfinite_differ, len(both)


@pytest.mark.parametrize("name, scenarios, random_case", [
    ("LuffHydraulics", luff_scenarios, luff_random_case),
    ("CraneController", controller_scenarios, controller_random_case)])
def test_both_flavours_give_the_same_statuses_messages_and_outputs(flavours, name, scenarios, random_case,
                                                                   tmp_path):
    rng = np.random.default_rng(20260522)
    cases = scenarios() + [random_case(rng, k) for k in range(RANDOM_CASES)]
    runs = run_both(flavours, name, cases, tmp_path)
    py, sa = runs["pythonfmu"], runs["standalone"]
    mismatches = [m for p, s in zip(py, sa) for m in compare_calls(p, s)]
    assert not mismatches, f"{len(mismatches)} differences, first: " + "\n".join(mismatches[:5])
    worst, missing, nonfinite, rows = deviations(py, sa)
    outputs = [v.name for kind in ("Real", "Boolean") for v in
               (luff_hydraulics.TABLE if name == "LuffHydraulics" else crane_controller.TABLE)
               if v.causality == "output" and v.type == kind]
    print(f"\n{name}: {len(cases)} cases ({RANDOM_CASES} random), {rows} output rows, worst deviation "
          f"over scale {worst.max():.3g} ({outputs[int(worst.argmax())]})")
    assert not missing and not nonfinite
    assert worst.max() <= TOLERANCE, dict(zip(outputs, worst.tolist()))
    # the random sets reach what they are for: refusals, saturation, both limiter states
    messages = [m for r in py for c in r["calls"] for _, m in c[2]]
    assert sum("invalid parameters" in m or "initialization failed" in m for m in messages) >= 10
    if name == "LuffHydraulics":
        assert any("saturated" in m for m in messages)
        assert sum("pressure iteration did not converge" in m for m in messages) >= 5
    else:
        assert sum(r["outputs"][-1] is not None and r["outputs"][-1][-1] == 1.0 for r in py) >= 100  # limiter on
        # the rated capacity limiter's states, each reached in many cases
        for flag in ("limiter.warning", "limiter.cutoff", "limiter.stability_trip"):
            k = outputs.index(flag)
            assert sum(any(o is not None and o[k] == 1.0 for o in r["outputs"]) for r in py) >= 100, flag
        slowed = outputs.index("limiter.factor")
        assert sum(any(o is not None and 0.0 < o[slowed] < 1.0 for o in r["outputs"]) for r in py) >= 100
    assert sum(r["outputs"][-1] is not None for r in py) > 0.8 * len(cases)
