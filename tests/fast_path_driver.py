"""Child process of tests/test_fast_path.py: one scenario of TruckCrane through fmpy's
FMU2Slave, printed as one JSON document.

``python fast_path_driver.py SCENARIO FMU`` runs with whatever TRUCK_CRANE_FAST_PATH the
test put in the environment; the test runs each scenario with the shim's fast path
off and on and compares everything: per step the statuses, every Real and Boolean
output, fmi2LastSuccessfulTime, and the messages (the fast path's own report of how
many steps it ran, which only one of the two runs has, is returned apart).
"""
from __future__ import annotations

import json
import math
import sys

from fmpy import extract, read_model_description

from hostile_driver import Host

H = 0.01
FAST_REPORT = "steps ran in the shim's fast path"


class Run:
    def __init__(self, md, unzipped, name="fast"):
        self.host = Host(md, unzipped, name=name)
        self.md = md
        self.reals = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.bools = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Boolean"]
        self.t = 0.0
        self.rows = []

    def set(self, **inputs):
        for name, value in inputs.items():
            self.host.set(name.replace("__", "."), value)

    def value(self, name):
        return self.host.call("getReal", [self.host.vr[name]])[1][0]

    def steps(self, until, program=None):
        """Steps of H up to ``until``; ``program(t)`` gives the inputs at each start."""
        while self.t < until - 1e-9:
            if program is not None:
                self.set(**program(self.t))
            status, _ = self.host.call("doStep", self.t, H)
            last = self.host.call("getRealStatus", 2)[1]            # fmi2LastSuccessfulTime
            reals = self.host.call("getReal", self.reals)[1]
            bools = self.host.call("getBoolean", self.bools)[1]
            self.rows.append(dict(t=self.t, status=status, last=last,
                                  reals=None if reals is None else [float(x) for x in reals],
                                  bools=None if bools is None else [bool(b) for b in bools]))
            if status != 0:
                return
            self.t += H

    def document(self):
        msgs = [(s, m) for s, m in self.host.messages if FAST_REPORT not in m]
        fast = sum(int(m.split(": ", 1)[1].split()[0]) for _, m in self.host.messages if FAST_REPORT in m)
        return dict(rows=self.rows, statuses=self.host.statuses, messages=msgs, fast_steps=fast)


def drive(t):
    """Slew past the damping matrix's rebuild angle, hoist the hook to the head (its end
    stop: the hook block two-blocks), telescope out against it."""
    slew = 0.25 if 1.0 <= t < 4.0 else 0.0
    return dict(slew__speed_cmd=slew, luff__speed_cmd=0.02 if t < 3.0 else 0.0,
                hoist__speed_cmd=0.6 if t >= 1.0 else 0.0, telescope__speed_cmd=0.2 if t >= 4.0 else 0.0)


def scenario_drive(md, unzipped):
    run = Run(md, unzipped)
    run.host.start([("hoist.rope_length_start", 2.5)])
    run.steps(2.0, drive)
    status, state = run.host.call("getFMUstate")
    run.steps(6.0, drive)
    run.host.call("setFMUstate", state)       # back to t = 2 s, and the same again
    run.t = 2.0
    run.steps(3.0, drive)
    run.set(slew__speed_cmd=math.nan)          # refused by Python, which then fails the steps
    run.steps(3.05)
    run.host.call("terminate")
    return run.document()


def scenario_luff_stop(md, unzipped):
    """Force-mode luffing pushed into its upper end stop, then let down."""
    run = Run(md, unzipped)
    run.host.start([("luff.mode", 1)])
    static = run.value("luff.cylinder_force_required")
    run.steps(3.0, lambda t: dict(luff__cylinder_force=static * (1.0 if t < 0.5 else 1.6)))
    run.steps(4.0, lambda t: dict(luff__cylinder_force=static * 0.9))
    run.host.call("terminate")
    return run.document()


def scenario_tipping(md, unzipped):
    """An 8 t load luffed down until the crane tips: the latch, then the refused step."""
    run = Run(md, unzipped)
    run.host.start([("load.mass", 8000.0), ("luff.angle_start", 1.0)])
    run.steps(20.0, lambda t: dict(luff__speed_cmd=-0.05))
    run.host.call("terminate")
    return run.document()


def scenario_misuse(md, unzipped):
    """Calls the fast path must leave to Python, each on a fresh instance after 0.5 s of
    steps: a step that does not start where the last ended, a step size of 0, NaN and
    -0.01, setting an output, a fixed parameter and an input to infinity, an unknown
    value reference; then (Python's answer) every later step."""
    cases = {
        "time jump": lambda r: r.host.call("doStep", r.t + 1.0, H),
        "h = 0": lambda r: r.host.call("doStep", r.t, 0.0),
        "h = NaN": lambda r: r.host.call("doStep", r.t, math.nan),
        "h < 0": lambda r: r.host.call("doStep", r.t, -H),
        "set an output": lambda r: r.host.call("setReal", [r.host.vr["rope.force"]], [1.0]),
        "set a fixed parameter": lambda r: r.host.call("setReal", [r.host.vr["load.mass"]], [1000.0]),
        "input = inf": lambda r: r.host.call("setReal", [r.host.vr["hoist.speed_cmd"]], [math.inf]),
        "unknown reference": lambda r: r.host.call("getReal", [10 ** 6]),
    }
    docs = {}
    for name, misuse in cases.items():
        run = Run(md, unzipped, name.replace(" ", "_"))
        run.host.start()
        run.steps(0.5, lambda t: dict(slew__speed_cmd=0.1))
        misuse(run)
        run.steps(0.6, lambda t: dict(slew__speed_cmd=0.1))
        run.host.call("terminate")
        docs[name] = run.document()
        run.host.call("freeInstance")
    rows = [r for d in docs.values() for r in d["rows"]]
    return dict(cases=docs, rows=rows, fast_steps=sum(d["fast_steps"] for d in docs.values()))


def scenario_instances_and_reset(md, unzipped):
    """Two instances stepped in turn with different inputs; then one is reset and runs again."""
    a, b = Run(md, unzipped, "a"), Run(md, unzipped, "b")
    a.host.start()
    b.host.start()
    for k in range(1, 101):
        a.steps(k * 0.02, lambda t: dict(slew__speed_cmd=0.1))
        b.steps(k * 0.02, lambda t: dict(hoist__speed_cmd=0.3, wind__speed=12.0))
    a.host.call("reset")
    a.t = 0.0
    a.host.start()
    a.steps(1.0, lambda t: dict(luff__speed_cmd=-0.02))
    a.host.call("terminate")
    b.host.call("terminate")
    doc_a, doc_b = a.document(), b.document()
    a.host.call("freeInstance")
    b.host.call("freeInstance")
    return dict(a=doc_a, b=doc_b, fast_steps=doc_a["fast_steps"] + doc_b["fast_steps"])


SCENARIOS = dict(drive=scenario_drive, luff_stop=scenario_luff_stop, tipping=scenario_tipping,
                 misuse=scenario_misuse,
                 instances_and_reset=scenario_instances_and_reset)

if __name__ == "__main__":
    name, fmu = sys.argv[1], sys.argv[2]
    md = read_model_description(fmu)
    print(json.dumps(SCENARIOS[name](md, extract(fmu))), flush=True)
