"""Child process of tests/test_last_successful_time.py: call sequences through fmpy's
FMU2Slave (raw FMI statuses), each call followed by fmi2GetRealStatus
(fmi2LastSuccessfulTime) and fmi2GetBooleanStatus (fmi2Terminated).

    python status_driver.py FMU

prints one JSON line per sequence: {"case", "calls": [[call, status, last_time,
last_time_status, terminated, terminated_status], ...]} (NaN as null), flushed, so a
crash names the sequence it happened in. The test runs it with the shim's fast path
on and off (TRUCK_CRANE_FAST_PATH) and for the standalone FMU.
"""
from __future__ import annotations

import ctypes
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from fmpy.fmi2 import fmi2Boolean, fmi2FMUstate, fmi2Real  # noqa: E402

from standalone_driver import Host  # noqa: E402

H = 0.01
LAST_SUCCESSFUL_TIME, TERMINATED = 2, 3     # fmi2StatusKind


class Sequence:
    def __init__(self, fmu, case):
        self.host = Host(fmu, "status")
        self.case, self.rows, self.t = case, [], 0.0

    def ask(self, label, status):
        last, done = fmi2Real(math.nan), fmi2Boolean(0)
        fn = self.host.slave._functions
        s1 = fn["fmi2GetRealStatus"](self.host.slave.component, LAST_SUCCESSFUL_TIME, ctypes.byref(last))
        s2 = fn["fmi2GetBooleanStatus"](self.host.slave.component, TERMINATED, ctypes.byref(done))
        value = last.value if math.isfinite(last.value) else None
        self.rows.append([label, status, value, s1, int(done.value), s2])

    def call(self, label, fname, *args):
        self.ask(label, self.host.raw(fname, *args))

    def start(self, start_time=0.0):
        self.call(f"setup({start_time})", "fmi2SetupExperiment", 0, 0.0, start_time, 0, 0.0)
        self.call("enter", "fmi2EnterInitializationMode")
        self.call("exit", "fmi2ExitInitializationMode")
        self.t = start_time

    def steps(self, n):
        for _ in range(n):
            self.call(f"step({self.t:g})", "fmi2DoStep", self.t, H, 1)
            self.t += H

    def get_state(self):
        state = fmi2FMUstate()
        self.call("get_state", "fmi2GetFMUstate", ctypes.byref(state))
        return state

    def emit(self):
        print(json.dumps({"case": self.case, "calls": self.rows}), flush=True)
        self.host.slave.freeInstance()


def refused_step(fmu):
    s = Sequence(fmu, "refused_step")
    s.ask("instantiated", 0)
    s.start()
    s.steps(3)
    s.call("step(5) refused", "fmi2DoStep", 5.0, H, 1)
    s.call("step(0.03) after", "fmi2DoStep", 0.03, H, 1)
    s.emit()


def reset(fmu):
    s = Sequence(fmu, "reset")
    s.start()
    s.steps(5)
    s.call("reset", "fmi2Reset")
    s.start(1.5)
    s.steps(2)
    s.call("reset again", "fmi2Reset")
    s.call("reset twice", "fmi2Reset")
    s.emit()


def refused_then_reset(fmu):
    s = Sequence(fmu, "refused_then_reset")
    s.start()
    s.steps(2)
    s.call("step(5) refused", "fmi2DoStep", 5.0, H, 1)
    s.call("reset", "fmi2Reset")
    s.start()
    s.steps(1)
    s.emit()


def set_state(fmu):
    s = Sequence(fmu, "set_state")
    s.start()
    s.steps(3)
    state = s.get_state()
    s.steps(2)
    s.call("set_state(0.03)", "fmi2SetFMUstate", state)
    s.t = 0.03
    s.steps(1)
    s.call("step(5) refused", "fmi2DoStep", 5.0, H, 1)
    s.call("set_state after refusal", "fmi2SetFMUstate", state)
    s.t = 0.03
    s.steps(2)
    size = ctypes.c_size_t()
    s.call("state_size", "fmi2SerializedFMUstateSize", state, ctypes.byref(size))
    blob = (ctypes.c_char * size.value)()
    s.call("serialize", "fmi2SerializeFMUstate", state, blob, size)
    copy = fmi2FMUstate()
    s.call("deserialize", "fmi2DeSerializeFMUstate", blob, size, ctypes.byref(copy))
    s.call("reset", "fmi2Reset")
    s.call("set_state after reset", "fmi2SetFMUstate", copy)
    s.t = 0.03
    s.steps(1)
    s.call("free_state", "fmi2FreeFMUstate", ctypes.byref(state))
    s.call("free_copy", "fmi2FreeFMUstate", ctypes.byref(copy))
    s.emit()


def main(argv):
    for sequence in (refused_step, reset, refused_then_reset, set_state):
        sequence(argv[1])
    print(json.dumps({"case": "end"}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
