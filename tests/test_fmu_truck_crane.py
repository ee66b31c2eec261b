"""TruckCrane FMU: interface, agreement with CraneSimulator, state, reset, Ecos, errors.

The FMU is built once per session with the project's own build script.  Every
dynamic check compares the FMU against :class:`truck_crane.simulator.CraneSimulator`
driven directly with the same inputs and the same step sizes: the FMU is a thin
adapter, so the two agree to rounding (tolerance 1e-12 of each output's largest
magnitude over the run).

Scenario: AD-16 defaults (3 t load hanging, elastic rope), winch speed command
stepping from 0 to 0.25 m/s at t = 0.5 s, communication step 0.01 s.
"""
import math
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.validation import validate_fmu

from truck_crane.parameters import PARAMETERS
from truck_crane.signals import INPUT_INDEX, INPUTS, OUTPUTS
from truck_crane.simulator import CraneSimulator

ROOT = Path(__file__).resolve().parent.parent
H = 0.01                 # communication step [s]
T_STEP = 0.5             # time of the hoist command step [s]
SPEED = 0.25             # hoist.speed_cmd after the step [m/s]
T_END = 3.0              # length of the fmpy reference run [s]
OUT_NAMES = [s.name for s in OUTPUTS]
BOOLEAN_OUTPUTS = [s.name for s in OUTPUTS if s.type == "Boolean"]
REAL_OUTPUTS = [s.name for s in OUTPUTS if s.type == "Real"]
FMI_OK, FMI_DISCARD, FMI_ERROR = 0, 2, 3


# --------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def fmu(project_build):
    """The session's build through build_fmu.py itself (tests/project_build.py)."""
    return project_build / "TruckCrane.fmu"


@pytest.fixture(scope="session")
def unzipped(fmu):
    return extract(str(fmu))


@pytest.fixture(scope="session")
def md(fmu):
    return read_model_description(str(fmu))


def grid_steps(n, h=H):
    """Start times and step sizes exactly as fmpy's co-simulation loop computes them."""
    starts = [k * h for k in range(n)]
    return starts, [(k + 1) * h - k * h for k in range(n)]


def speed_at(t):
    return SPEED if t >= T_STEP - 1e-9 else 0.0


def run_direct(n, parameters=None, steps=None):
    """CraneSimulator with the scenario's inputs: outputs after init and after each step."""
    sim = CraneSimulator(parameters)
    sim.initialize(0.0)
    starts, sizes = steps or grid_steps(n)
    rows = [sim.outputs().copy()]
    u = sim.inputs.copy()
    for t, h in zip(starts, sizes):
        u[INPUT_INDEX["hoist.speed_cmd"]] = speed_at(t)
        sim.set_inputs(u)
        sim.step(h)
        rows.append(sim.outputs().copy())
    return np.array(rows)


@pytest.fixture(scope="session")
def reference():
    return run_direct(round(T_END / H))


@pytest.fixture(scope="session")
def fmpy_run(fmu, md, unzipped):
    """simulate_fmu over T_END with the hoist step as an input table; (result, wall time)."""
    rows = [(0.0, 0.0), (T_STEP, 0.0), (T_STEP, SPEED), (T_END, SPEED)]
    others = [s.name for s in INPUTS if s.name != "hoist.speed_cmd"]   # held at zero
    signal = np.array([(t, v) + (0.0,) * len(others) for t, v in rows],
                      dtype=[("time", float), ("hoist.speed_cmd", float)] + [(n, float) for n in others])
    inst = Instance(md, unzipped, "fmpy_run", init=False)
    wall = time.perf_counter()
    result = simulate_fmu(str(fmu), model_description=md, fmu_instance=inst.slave, stop_time=T_END,
                          output_interval=H, input=signal, output=OUT_NAMES)
    wall = time.perf_counter() - wall
    inst.free()
    return result, wall


def as_matrix(rows_or_result):
    if isinstance(rows_or_result, np.ndarray) and rows_or_result.dtype.names:
        return np.column_stack([rows_or_result[n].astype(float) for n in OUT_NAMES])
    return np.asarray(rows_or_result, dtype=float)


def assert_outputs_equal(actual, expected, rtol=1e-12):
    """Per output: |a - e| <= rtol * (largest |e| of that output over the run, at least 1e-300)."""
    a, e = as_matrix(actual), as_matrix(expected)
    assert a.shape == e.shape
    scale = np.maximum(np.abs(e).max(axis=0), 1e-300)
    err = np.abs(a - e) / scale
    worst = int(np.argmax(err.max(axis=0)))
    assert err.max() <= rtol, f"{OUT_NAMES[worst]}: relative deviation {err[:, worst].max():.3g}"


class Instance:
    """fmpy FMU2Slave with logging on and the log captured; freed without dlclose.

    (fmpy's ``freeInstance`` unloads the pythonfmu binary while the interpreter
    still holds objects it created, which can corrupt the heap at exit.)
    """

    def __init__(self, md, unzipped, name, init=True, parameters=None):
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.messages = []
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(
            lambda env, inst, status, cat, msg: self.messages.append((status, msg.decode())))
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._cb = cb
        self.slave.instantiate(callbacks=cb, loggingOn=True)
        self.out_real = [self.vr[n] for n in REAL_OUTPUTS]
        self.out_bool = [self.vr[n] for n in BOOLEAN_OUTPUTS]
        self.t = 0.0
        if init:
            self.initialize(parameters)

    def initialize(self, parameters=None):
        s = self.slave
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for name, value in (parameters or {}).items():
            if PARAMETERS[name].type == "Integer":
                s.setInteger([self.vr[name]], [int(value)])
            else:
                s.setReal([self.vr[name]], [float(value)])
        s.exitInitializationMode()
        self.t = 0.0

    def outputs(self):
        values = dict(zip(REAL_OUTPUTS, self.slave.getReal(self.out_real)))
        values.update(zip(BOOLEAN_OUTPUTS, map(float, self.slave.getBoolean(self.out_bool))))
        return np.array([values[n] for n in OUT_NAMES])

    def step(self, h=H):
        """One scenario step at the fmpy grid time; returns the outputs afterwards."""
        k = round(self.t / H)
        start, size = (k * H, (k + 1) * H - k * H) if math.isclose(self.t, k * H) else (self.t, h)
        self.slave.setReal([self.vr["hoist.speed_cmd"]], [speed_at(start)])
        self.slave.doStep(start, size)
        self.t = start + size
        return self.outputs()

    def run(self, n):
        return np.array([self.step() for _ in range(n)])

    def errors(self):
        return [m for status, m in self.messages if status == FMI_ERROR]

    def free(self):
        self.slave.fmi2FreeInstance(self.slave.component)


# --------------------------------------------------------------------------- interface
def test_model_description_validates(fmu):
    assert validate_fmu(str(fmu)) == []


def test_interface_is_the_physics_package_lists(md):
    by_causality = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, []).append(v)
    assert [v.name for v in by_causality["input"]] == [s.name for s in INPUTS]
    assert [v.name for v in by_causality["output"]] == OUT_NAMES
    assert [v.name for v in by_causality["parameter"]] == list(PARAMETERS)
    for v, s in zip(by_causality["input"] + by_causality["output"], INPUTS + OUTPUTS):
        assert v.type == s.type and v.description
        if s.type == "Real":
            assert v.unit == s.unit and v.declaredType is not None
    for v in by_causality["parameter"]:
        p = PARAMETERS[v.name]
        assert v.type == p.type and v.variability == "fixed" and v.description
        assert (float(v.min), float(v.max), float(v.start)) == (p.min, p.max, p.value)
        if p.type == "Real":
            assert v.unit == p.unit


def test_outputs_have_no_direct_feedthrough_and_are_initial_unknowns(md):
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    assert all(u.dependencies == [] for u in md.outputs)
    assert [u.variable for u in md.initialUnknowns] == outputs


def test_experiment_and_capabilities(md, fmu):
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 20.0, 0.01)
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate
    assert cs.canSerializeFMUstate and not cs.canBeInstantiatedOnlyOncePerProcess
    import zipfile
    names = zipfile.ZipFile(fmu).namelist()
    requirements = zipfile.ZipFile(fmu).read("resources/requirements.txt").decode().split()
    assert {"numpy", "scipy"} <= set(requirements)
    # the slave module under a name of its own build (crane_fmi.builder)
    slave_module = zipfile.ZipFile(fmu).read("resources/slavemodule.txt").decode()
    digest = zipfile.ZipFile(fmu).read("resources/bundle_digest.txt").decode()
    assert slave_module == f"truck_crane_slave_{digest[:16]}"
    for needed in ("resources/truck_crane/data/ad16.toml", "resources/truck_crane/generated/crane_eom.py",
                   "resources/truck_crane/simulator.py", f"resources/{slave_module}.py"):
        assert needed in names
    native = ROOT / "fmu_src" / "truck_crane" / "_native"
    for lib in (native.glob("*.so") if native.is_dir() else ()):
        assert f"resources/truck_crane/_native/{lib.name}" in names
    assert not any(Path(n).name.startswith(".") for n in names)
    # what only builds or documents the FMU stays out, and nothing is deflated: every
    # simulate_fmu call unzips the whole FMU (crane_fmi.builder)
    assert "resources/truck_crane/_native/source_hash.txt" in names
    assert not [n for n in names if n.endswith((".c", ".h")) or "/derivation/" in n
                or n.endswith(("crane_fmi/builder.py", "_docs.py"))], names
    assert {i.compress_type for i in zipfile.ZipFile(fmu).infolist()} == {zipfile.ZIP_STORED}


# --------------------------------------------------------------------------- dynamics
def test_fmpy_simulation_matches_the_simulator(fmpy_run, reference):
    result, wall = fmpy_run
    np.testing.assert_allclose(result["time"], np.arange(len(reference)) * H, rtol=0, atol=1e-12)
    assert_outputs_equal(result, reference)
    print(f"fmpy: {wall / T_END:.3f} s wall per simulated second")
    # the scenario does something: the rope force rises while the load is lifted
    rope = result["rope.force"]
    assert rope.max() > rope[0] > 0.0


def test_variable_communication_step_size(md, unzipped):
    sizes = [0.01, 0.02, 0.005, 0.03, 0.001, 0.034]
    starts = list(np.cumsum([0.0] + sizes[:-1]))
    inst = Instance(md, unzipped, "variable")
    rows = [inst.outputs()]
    for t, h in zip(starts, sizes):
        inst.slave.doStep(t, h)
        rows.append(inst.outputs())
    inst.free()
    assert_outputs_equal(np.array(rows), run_direct(len(sizes), steps=(starts, sizes)))


def test_get_set_and_serialized_state_reproduce_the_run(md, unzipped):
    inst = Instance(md, unzipped, "state")
    s = inst.slave
    inst.run(100)                                    # to t = 1 s
    state = s.getFMUstate()
    blob = s.serializeFMUstate(state)
    first = inst.run(100)                            # to t = 2 s
    s.setFMUstate(state)
    inst.t = 1.0
    again = inst.run(100)
    np.testing.assert_array_equal(again, first)

    restored = s.deSerializeFMUstate(blob)
    s.setFMUstate(restored)
    inst.t = 1.0
    np.testing.assert_array_equal(inst.run(100), first)
    s.freeFMUstate(state)
    s.freeFMUstate(restored)
    inst.free()

    # a fresh instance (no initialization) continues from the serialized state alone
    fresh = Instance(md, unzipped, "fresh", init=False)
    state = fresh.slave.deSerializeFMUstate(blob)
    fresh.slave.setFMUstate(state)
    fresh.t = 1.0
    np.testing.assert_array_equal(fresh.run(100), first)
    fresh.slave.freeFMUstate(state)
    fresh.free()


def test_reset_starts_over(md, unzipped, reference):
    inst = Instance(md, unzipped, "reset", parameters={"load.mass": 1500.0})
    inst.run(20)
    inst.slave.reset()                               # pythonfmu re-creates the slave object
    inst.initialize()                                # defaults again: load.mass not carried over
    rows = np.array([inst.outputs()] + list(inst.run(60)))
    inst.free()
    assert_outputs_equal(rows, reference[:61])


def test_two_instances_with_different_loads_stay_independent(md, unzipped, reference):
    light = {"load.mass": 1000.0}
    a = Instance(md, unzipped, "heavy")                  # default load.mass
    b = Instance(md, unzipped, "light", parameters=light)
    rows_a, rows_b = [a.outputs()], [b.outputs()]
    for _ in range(60):                                  # interleaved stepping
        rows_a.append(a.step())
        rows_b.append(b.step())
    a.free()
    b.free()
    assert_outputs_equal(np.array(rows_a), reference[:61])
    assert_outputs_equal(np.array(rows_b), run_direct(60, light))
    rope = OUT_NAMES.index("rope.force")
    assert rows_b[0][rope] < 0.5 * rows_a[0][rope]


def test_runs_in_ecos_like_fmpy(fmu, fmpy_run):
    import ecospy
    ecospy.EcosLib.set_log_level("warn")
    n = 100                                              # 1 s
    structure = ecospy.EcosSimulationStructure()
    structure.add_model("crane", str(fmu))
    sim = ecospy.EcosSimulation(structure=structure, step_size=H)
    try:
        sim.init()

        def read():
            return [float(sim.get_bool(f"crane::{name}")) if name in BOOLEAN_OUTPUTS
                    else sim.get_real(f"crane::{name}") for name in OUT_NAMES]

        rows = [read()]
        for k in range(n):
            sim.set_real("crane::hoist.speed_cmd", speed_at(k * H))
            sim.step(1)
            rows.append(read())
        sim.terminate()
    finally:
        sim.free()
    # Ecos steps with h = 0.01 exactly, fmpy with (k+1)*0.01 - k*0.01: equal to rounding
    assert_outputs_equal(np.array(rows), as_matrix(fmpy_run[0])[:n + 1], rtol=1e-9)
    assert_outputs_equal(np.array(rows), run_direct(n, steps=([k * H for k in range(n)], [H] * n)))


# --------------------------------------------------------------------------- errors
@pytest.mark.parametrize("name, value", [("load.mass", -1.0), ("hoist.falls", 40)])
def test_parameter_out_of_range_is_an_error_naming_it(md, unzipped, name, value):
    p = PARAMETERS[name]
    inst = Instance(md, unzipped, "bad", parameters={name: value})
    errors = inst.errors()
    assert any(name in m and f"[{p.min:g}, {p.max:g}]" in m for m in errors), inst.messages
    with pytest.raises(FMICallException) as info:
        inst.slave.doStep(0.0, H)
    assert info.value.status == FMI_DISCARD             # pythonfmu 0.7.0 cannot return fmi2Error
    inst.free()


def test_inconsistent_parameters_are_reported_by_the_physics_package(md, unzipped):
    # within its own table range, but longer than the boom can telescope
    length = PARAMETERS["boom.length_max"].value + 0.5
    assert length <= PARAMETERS["boom.length_start"].max
    inst = Instance(md, unzipped, "inconsistent", parameters={"boom.length_start": length})
    assert any("boom.length_start" in m for m in inst.errors()), inst.messages
    with pytest.raises(FMICallException):
        inst.slave.doStep(0.0, H)
    inst.free()


def test_nan_input_refuses_the_step_and_keeps_the_state(md, unzipped, reference):
    inst = Instance(md, unzipped, "nan")
    inst.run(10)
    state = inst.slave.getFMUstate()
    before = inst.outputs()
    inst.slave.setReal([inst.vr["luff.speed_cmd"]], [float("nan")])
    with pytest.raises(FMICallException) as info:
        inst.slave.doStep(0.1, H)
    assert info.value.status == FMI_DISCARD
    assert any("luff.speed_cmd" in m for m in inst.errors()), inst.messages
    np.testing.assert_array_equal(inst.outputs(), before)
    inst.slave.setFMUstate(state)                        # the saved state steps on normally
    inst.t = 0.1
    rows = inst.run(10)
    inst.slave.freeFMUstate(state)
    inst.free()
    assert_outputs_equal(rows, reference[11:21])


def test_get_real_serves_changing_value_reference_lists(md, unzipped):
    """The slave validates a value-reference list once and reuses it while the host
    repeats it; other lists (subsets, other orders, repeats, inputs and parameters)
    in between must be served with the current values."""
    inst = Instance(md, unzipped, "vr_lists")
    reference = run_direct(3)
    vr = inst.vr
    mass, speed = vr["load.mass"], vr["hoist.speed_cmd"]
    lists = [inst.out_real[::-1], inst.out_real[5:9], [inst.out_real[3]] * 3 + [mass, speed]]
    for k in range(1, 4):
        inst.step()
        expected = dict(zip(OUT_NAMES, reference[k]))
        by_vr = {vr[n]: expected[n] for n in REAL_OUTPUTS}
        by_vr.update({mass: PARAMETERS["load.mass"].value, speed: speed_at((k - 1) * H)})
        for vrs in lists + lists[::-1]:
            got = inst.slave.getReal(vrs)
            assert got == pytest.approx([by_vr[v] for v in vrs], rel=1e-12, abs=1e-300), vrs
        bools = inst.out_bool[::-1]
        assert inst.slave.getBoolean(bools) == [bool(expected[n]) for n in BOOLEAN_OUTPUTS[::-1]]
    assert not inst.errors()
    inst.free()


_FRESH_START = (   # a host that instantiates, initializes and steps the FMU once
    "import sys, os\n"
    "from fmpy import read_model_description, extract\n"
    "from fmpy.fmi2 import FMU2Slave\n"
    "md = read_model_description(sys.argv[1])\n"
    "s = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), instanceName='a',\n"
    "              modelIdentifier=md.coSimulation.modelIdentifier)\n"
    "s.instantiate(); s.setupExperiment(startTime=0.0)\n"
    "s.enterInitializationMode(); s.exitInitializationMode()\n"
    "s.doStep(0.0, 0.01)\n")


def _fresh_host(code: str, fmu, cwd):
    """Run ``code`` with the FMU's path as argv[1] in a fresh interpreter that cannot
    see the source tree (no PYTHONPATH); its completed process, checked for rc 0."""
    import os
    import subprocess
    import sys
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", code, str(fmu)], capture_output=True, text=True,
                         cwd=cwd, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    return out


def test_the_fmu_runs_its_bundled_packages(fmu, tmp_path):
    """In a fresh interpreter that cannot see the source tree, the FMU runs on the
    truck_crane it carries in its resources."""
    code = (
        "import sys, fmpy\n"
        "sys.path = [p for p in sys.path if 'fmu_src' not in p]\n"
        "msgs = []\n"
        "fmpy.simulate_fmu(sys.argv[1], stop_time=0.02, output_interval=0.01, debug_logging=True,\n"
        "                  logger=lambda *a: msgs.append(a[-1].decode() if isinstance(a[-1], bytes) else str(a[-1])))\n"
        "print([m for m in msgs if 'truck_crane from' in m])\n")
    out = _fresh_host(code, fmu, tmp_path)
    assert "truck_crane from" in out.stdout and "fmu_src" not in out.stdout, out.stdout


def test_start_up_imports_no_scipy(fmu, tmp_path):
    """A fresh host that instantiates, initializes (static equilibrium, sub-step
    choice) and steps the FMU has not imported scipy: it costs more than the run."""
    code = (
        _FRESH_START +
        "print('modules:', sorted({m.split('.')[0] for m in sys.modules} & {'scipy', 'truck_crane'}))\n"
        "sys.stdout.flush(); os._exit(0)\n")
    out = _fresh_host(code, fmu, tmp_path)
    assert "modules: ['truck_crane']" in out.stdout, out.stdout


def test_start_up_skips_the_fmu_builder_and_the_toml_parser(fmu, tmp_path):
    """A fresh host's instantiation imports neither pythonfmu's FMU builder (the slaves
    import pythonfmu's slave modules without its package __init__), nor tomllib (the
    bundled JSON cache of the parameter table), nor hashlib, logging (truck_crane's
    loggers are made at their first message) or dataclasses; and pythonfmu still works
    as a package afterwards: its own __init__ runs at the first use of another name."""
    code = (
        _FRESH_START +
        "print('loaded:', [m for m in ('pythonfmu.builder', 'tomllib', 'hashlib', 'logging', 'dataclasses')\n"
        "                  if m in sys.modules])\n"
        "import pythonfmu\n"
        "from pythonfmu import FmuBuilder\n"
        "base = sys.modules['pythonfmu.fmi2slave'].Fmi2Slave\n"
        "print('package:', pythonfmu.__version__, pythonfmu.Fmi2Slave is base, FmuBuilder.__name__)\n"
        "s.doStep(0.01, 0.01); s.terminate(); s.freeInstance()\n"
        "print('done')\n"
        "sys.stdout.flush(); os._exit(0)\n")
    out = _fresh_host(code, fmu, tmp_path)
    assert "loaded: []" in out.stdout, out.stdout
    assert "package: 0.7.0 True FmuBuilder" in out.stdout and "done" in out.stdout, out.stdout


def test_without_its_native_library_the_fmu_runs_on_the_python_kernels(fmu, tmp_path):
    """A host whose platform library is missing from the extraction (the FMU carries no
    C sources to build one): the Python kernels, and the outputs of the native run. Two
    processes: one process keeps the library it loaded for later extractions."""
    code = (
        "import glob, os, sys, fmpy, numpy as np\n"
        "d = fmpy.extract(sys.argv[1])\n"
        "drop = os.path.basename(os.getcwd()) == 'drop'\n"
        "libs = glob.glob(os.path.join(d, 'resources', 'truck_crane', '_native', 'libcrane_eom-*'))\n"
        "for lib in libs if drop else ():\n"
        "    os.unlink(lib)\n"
        "msgs = []\n"
        "res = fmpy.simulate_fmu(d, stop_time=0.1, output_interval=0.01, debug_logging=True,\n"
        "    logger=lambda *a: msgs.append(a[-1].decode() if isinstance(a[-1], bytes) else str(a[-1])))\n"
        "print('libraries:', len(libs), 'kernel:', [m.split(', ')[1] for m in msgs if 'initialized at' in m])\n"
        "np.save('out.npy', np.array([list(r) for r in res], dtype=float))\n"
        "sys.stdout.flush(); os._exit(0)\n")
    runs = {}
    for case in ("keep", "drop"):
        (tmp_path / case).mkdir()
        out = _fresh_host(code, fmu, tmp_path / case)
        runs[case] = (out.stdout, np.load(tmp_path / case / "out.npy"))
    assert "kernel: ['native kernel']" in runs["keep"][0], runs["keep"][0]
    assert "kernel: ['python kernel']" in runs["drop"][0] and "libraries: 0" not in runs["drop"][0], runs["drop"][0]
    native, python = runs["keep"][1], runs["drop"][1]
    assert native.shape == python.shape and len(native) == 11
    np.testing.assert_allclose(python, native, rtol=1e-8, atol=1e-9)


def test_fmu_bundles_the_win64_kernel_beside_the_linux_one(fmu):
    """Both libraries of the current sources in resources/truck_crane/_native/: the
    loader takes the one named for the host's platform (tests/test_native_win64.py)."""
    import zipfile
    from truck_crane import native_build
    from tools import mingw_compiler
    mingw_compiler("without it the FMU carries no win64 kernel")
    with zipfile.ZipFile(fmu) as zf:
        libs = sorted(n.rsplit("/", 1)[1] for n in zf.namelist() if "/_native/libcrane_eom-" in n)
    assert libs == sorted([native_build.library_name(),
                           native_build.library_name(native_build.WIN64_TAG)]), libs


def test_force_hoist_mode_starts_from_the_static_rope_force(md, unzipped):
    """hoist.mode = 1: the hoist.force input defaults to the static rope force."""
    parameters = {"hoist.mode": 1}
    inst = Instance(md, unzipped, "force_hoist", parameters=parameters)
    sim = CraneSimulator(parameters)
    sim.initialize(0.0)
    static = sim.inputs[INPUT_INDEX["hoist.force"]]
    assert static > 0.0
    assert inst.slave.getReal([inst.vr["hoist.force"]]) == [static]
    rows = [inst.outputs()]
    for k in range(20):
        inst.slave.doStep(k * H, (k + 1) * H - k * H)
        sim.step((k + 1) * H - k * H)
        rows.append(inst.outputs())
    inst.free()
    sim_rows = np.array(rows)
    assert_outputs_equal(sim_rows[-1:], sim.outputs()[None, :])


def test_docs_variable_list_is_current():
    from crane_fmi.tables.truck_crane_docs import render
    text = (ROOT / "docs" / "fmu.md").read_text()
    assert render(text) == text, "run: python -m crane_fmi.tables.truck_crane_docs"


def test_ecos_command_preloads_libpython_only_for_an_fmu_without_the_shim(fmu, tmp_path):
    from crane_fmi.ecos_command import ecos_command, libpython_path
    from crane_fmi.shim_build import compiler
    argv, env = ecos_command(fmu, stop_time=0.1, step_size=H)
    assert Path(argv[0]).is_file() and argv[1:4] == ["simulate", "--path", str(fmu.resolve())]
    if compiler("linux64"):     # the shim loads libpython itself
        assert "LD_PRELOAD" not in env and env["PYTHONPATH"]
    raw = tmp_path / "TruckCrane.fmu"      # pythonfmu's own library as the binary
    with zipfile.ZipFile(fmu) as zf, zipfile.ZipFile(raw, "w") as out:
        for name in zf.namelist():
            if name != "binaries/linux64/libpythonfmu-export.so":
                out.writestr(name, zf.read(name))
    assert libpython_path().is_file() and str(libpython_path()) in ecos_command(raw)[1]["LD_PRELOAD"]
