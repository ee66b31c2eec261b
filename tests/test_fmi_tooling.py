"""crane_fmi tooling: variable table, model description, TableSlave semantics through fmpy."""
import textwrap
import importlib.util
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from crane_fmi import shim_build
from crane_fmi.builder import build_fmu
from crane_fmi.variables import Variable, VariableTable, real_input, real_output

PROBE = textwrap.dedent('''
    from pythonfmu.fmi2slave import Fmi2Slave
    from crane_fmi.slave_base import TableSlave
    from crane_fmi.variables import (VariableTable, boolean_parameter, real_input, real_output,
                                     real_parameter, integer_parameter)

    class ToolingProbe(TableSlave, Fmi2Slave):
        """Counter plus gain, to test the tooling."""
        variable_table = VariableTable([
            real_input("u", "m", "Input length.", 0.0),
            real_output("y", "m", "k*u + number of steps.", depends_on=("u",)),
            real_parameter("k", "1", "Gain.", 2.0, min=0.0, max=10.0, variability="tunable"),
            integer_parameter("n.offset", "Integer offset added to y.", 0, -5, 5),
            boolean_parameter("fail_in_step", "Raise inside advance().", False),
        ])
        def initialize_model(self, p):
            self.k, self.offset, self.fail = p["k"], p["n.offset"], p["fail_in_step"]
            self.count = 0
        def advance(self, t, h):
            if self.fail:
                raise RuntimeError("deliberate failure")
            self.count += 1
            self.values[1] = self.k * self.values[0] + self.count + self.offset
        def get_model_state(self):
            return [self.count]
        def set_model_state(self, s):
            self.count = int(s[0])
''')


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory):
    src = tmp_path_factory.mktemp("src") / "tooling_probe_slave.py"
    src.write_text(PROBE)
    return build_fmu(src, tmp_path_factory.mktemp("dist"), quiet=True)


class Instance:
    """fmpy FMU2Slave with logging on and messages captured."""

    def __init__(self, fmu):
        md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.messages = []
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName="probe")
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, cat, msg: self.messages.append((status, msg.decode())))
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._cb = cb
        self.slave.instantiate(callbacks=cb, loggingOn=True)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()


def test_model_description_validates_and_carries_units(probe_fmu):
    assert validate_fmu(str(probe_fmu)) == []
    md = read_model_description(str(probe_fmu))
    assert {u.name for u in md.unitDefinitions} == {"m", "1"}
    y = next(v for v in md.modelVariables if v.name == "y")
    assert y.unit == "m" and y.declaredType.name == "Length" and y.description
    k = next(v for v in md.modelVariables if v.name == "k")
    assert (float(k.min), float(k.max)) == (0.0, 10.0)
    assert [d.name for d in md.outputs[0].dependencies] == ["u"]
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.defaultExperiment.stepSize is not None


def test_rebuild_replaces_the_fmu(probe_fmu, tmp_path):
    again = build_fmu(_script_of(probe_fmu, tmp_path), probe_fmu.parent, quiet=True)
    assert again == probe_fmu and validate_fmu(str(again)) == []
    names = zipfile.ZipFile(again).namelist()
    assert "resources/requirements.txt" in names and "resources/crane_fmi/slave_base.py" in names
    # bytecode only as built from the archive's own sources: hash-checked pycs, one per
    # .py (never a host's stale cache); a source that differs from its hash is recompiled
    zf = zipfile.ZipFile(again)
    pycs = [n for n in names if "__pycache__" in n]
    sources = [n for n in names if n.startswith("resources/") and n.endswith(".py")]
    assert sorted(importlib.util.source_from_cache(n) for n in pycs) == sorted(sources)
    for n in pycs:
        data = zf.read(n)
        assert data[:4] == importlib.util.MAGIC_NUMBER and int.from_bytes(data[4:8], "little") == 0b11
        assert data[8:16] == importlib.util.source_hash(zf.read(importlib.util.source_from_cache(n)))


def _script_of(fmu, tmp_path):
    script = tmp_path / "tooling_probe_slave.py"
    zf = zipfile.ZipFile(fmu)      # the slave module is named after its build (crane_fmi.builder)
    script.write_bytes(zf.read(f"resources/{zf.read('resources/slavemodule.txt').decode()}.py"))
    return script


def test_values_served_by_value_reference(probe_fmu):
    inst = Instance(probe_fmu)
    s, vr = inst.slave, inst.vr
    s.setInteger([vr["n.offset"]], [3])
    s.exitInitializationMode()
    s.setReal([vr["u"]], [1.5])
    s.doStep(0.0, 0.1)
    assert s.getReal([vr["y"], vr["u"]]) == [2 * 1.5 + 1 + 3, 1.5]
    assert s.getInteger([vr["n.offset"]]) == [3]
    assert s.getBoolean([vr["fail_in_step"]]) == [False]
    inst.close()


def test_state_restore_is_bit_identical(probe_fmu):
    inst = Instance(probe_fmu)
    s, vr = inst.slave, inst.vr
    s.exitInitializationMode()
    s.setReal([vr["u"]], [0.1])
    s.doStep(0.0, 0.1)
    state = s.getFMUstate()
    blob = s.serializeFMUstate(state)
    s.doStep(0.1, 0.1)
    first = s.getReal([vr["y"]])
    s.setReal([vr["u"]], [7.0])
    s.doStep(0.2, 0.1)
    s.setFMUstate(state)
    s.doStep(0.1, 0.1)
    assert s.getReal([vr["y"]]) == first
    restored = s.deSerializeFMUstate(blob)
    s.setFMUstate(restored)
    s.doStep(0.1, 0.1)
    assert s.getReal([vr["y"]]) == first
    s.freeFMUstate(state)
    s.freeFMUstate(restored)
    inst.close()


@pytest.mark.parametrize("case", ["bad_parameter", "nan_input", "exception_in_step"])
def test_errors_are_logged_and_refuse_the_step(probe_fmu, case):
    inst = Instance(probe_fmu)
    s, vr = inst.slave, inst.vr
    if case == "bad_parameter":
        s.setReal([vr["k"]], [20.0])
    if case == "exception_in_step":
        s.setBoolean([vr["fail_in_step"]], [True])
    s.exitInitializationMode()
    if case == "nan_input":
        s.setReal([vr["u"]], [float("nan")])
    with pytest.raises(FMICallException) as info:
        s.doStep(0.0, 0.1)
    assert info.value.status == 2  # fmi2Discard: pythonfmu 0.7.0 cannot return fmi2Error
    errors = [m for status, m in inst.messages if status == 3]
    expected = {"bad_parameter": "k=20", "nan_input": "non-finite value for ['u']",
                "exception_in_step": "deliberate failure"}[case]
    assert any(expected in m for m in errors), inst.messages
    s.freeInstance()


def test_table_rejects_inconsistent_variables():
    with pytest.raises(ValueError, match="description"):
        Variable("x", "input")
    with pytest.raises(KeyError, match="unit"):
        real_input("x", "furlong", "Unknown unit.")
    with pytest.raises(ValueError, match="duplicate"):
        VariableTable([real_input("x", "m", "A."), real_input("x", "m", "B.")])
    with pytest.raises(ValueError, match="unknown inputs"):
        VariableTable([real_output("y", "m", "Y.", depends_on=("nope",))])


def test_cached_value_reference_lists_follow_every_change(probe_fmu):
    """get_*/set_* validate a value-reference list once and reuse it while the host
    repeats it: other lists, new values and bad values must still be served right."""
    inst = Instance(probe_fmu)
    s, vr = inst.slave, inst.vr
    u, y, k = vr["u"], vr["y"], vr["k"]
    s.exitInitializationMode()
    s.setReal([u], [1.5])
    s.doStep(0.0, 0.1)                                  # y = 2 * 1.5 + 1
    for _ in range(2):                                  # the second round hits the cache
        assert s.getReal([y, u]) == [4.0, 1.5]
        assert s.getReal([u]) == [1.5]
        assert s.getReal([u, y]) == [1.5, 4.0]
        assert s.getReal([k, y, k]) == [2.0, 4.0, 2.0]
    s.setReal([u], [2.0])                               # same list, new value
    s.doStep(0.1, 0.1)                                  # y = 2 * 2 + 2
    assert s.getReal([y, u]) == [6.0, 2.0]
    assert s.getInteger([vr["n.offset"]]) == [0]
    assert s.getBoolean([vr["fail_in_step"]]) == [False]
    s.setReal([k], [5.0])                               # in range: no message
    assert not [m for status, m in inst.messages if status == 3]
    s.setReal([k], [20.0])                              # same list, out of range: reported
    s.setReal([u], [float("nan")])                      # same list, non-finite: refused
    errors = [m for status, m in inst.messages if status == 3]
    assert any("k=20" in m for m in errors) and any("non-finite value for ['u']" in m for m in errors)
    assert s.getReal([u, k]) == [2.0, 20.0]
    # an Integer through get_real: the C shim refuses it before pythonfmu (which cannot
    # refuse it); an unshimmed build's slave answers NaN and logs it
    if shim_build.compiler("linux64") is not None:
        with pytest.raises(FMICallException) as refused:
            s.getReal([vr["n.offset"]])
        assert refused.value.status == 3
        assert any(f"value reference {vr['n.offset']} (vr[0]) is not a Real variable" in m
                   for _, m in inst.messages)
    else:
        assert np.isnan(s.getReal([vr["n.offset"]])).all()
        assert any("get_real with invalid value references" in m for _, m in inst.messages)
    assert s.getReal([u]) == [2.0]                      # the valid list still served
    s.freeInstance()
