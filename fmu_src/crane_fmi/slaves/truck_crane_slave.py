"""pythonfmu slave of the TruckCrane FMU (thin adapter over truck_crane.simulator.CraneSimulator)."""
import os as _os
import sys as _sys

# Use the packages bundled with *this* FMU: drop cached project modules that were
# imported from another FMU's resources or whose files are gone (fmpy deletes
# extracted FMUs).  pythonfmu is exempt: it is imported completely.  Every folder in
# resources/ counts as a bundled package (truck_crane is a namespace package, it
# has no __init__.py).
# (pythonfmu may re-run this file in a cached module whose __file__ is gone: the
# C wrapper puts the current resources folder first on sys.path.)
# Plain loops, no comprehensions: pythonfmu may run this code with separate global and
# local namespaces, and a comprehension would read the globals of an earlier run.
_HERE = ""
for _d in (_sys.path[0], _os.path.dirname(_os.path.abspath(__file__))):
    if _os.path.isfile(_os.path.join(_d, _os.path.basename(__file__))):
        _HERE = _d
        break
_BUNDLED = set()
for _n in (_os.listdir(_HERE) if _HERE else ()):
    if _n != "pythonfmu" and _os.path.isdir(_os.path.join(_HERE, _n)) and not _n.startswith((".", "_")):
        _BUNDLED.add(_n)
_PROJECT = _BUNDLED | {"crane_fmi", "crane_parts", "truck_crane"}
# Except: an earlier extraction of the same build (same resources/bundle_digest.txt,
# written by crane_fmi.builder) already imported them; its modules are reused, whose
# folder may be gone, so that a host extracting the FMU again and again does not keep
# one copy per extraction alive (pythonfmu never frees a slave class).  The registry
# maps digest -> the folders of extractions that imported the bundle (recorded below
# only when that folder's own bundle was complete), so a host-installed copy never
# qualifies and different builds never share a package they both bundle.
_DIGEST = ""
if _HERE:
    try:
        with open(_os.path.join(_HERE, "bundle_digest.txt")) as _f:
            _DIGEST = _f.read().strip()
    except OSError:
        _DIGEST = ""
_REGISTRY = getattr(_sys.modules.get("_crane_fmu_bundles"), "folders", None)
if _REGISTRY is None:
    import types as _types
    _sys.modules["_crane_fmu_bundles"] = _types.ModuleType("_crane_fmu_bundles")
    _REGISTRY = _sys.modules["_crane_fmu_bundles"].folders = {}
_OLD = _REGISTRY.get(_DIGEST, ()) if _DIGEST else ()
for _key in list(_sys.modules):
    if _key.split(".")[0] not in _PROJECT:
        continue
    _file = getattr(_sys.modules[_key], "__file__", None) or ""  # namespace packages: none
    # kept: this build's copy, or another build's copy of a package this FMU does not
    # bundle (its folder may be gone; that FMU's code still imports from it lazily)
    _from_old = False
    for _d in list(_REGISTRY):
        for _o in (_REGISTRY[_d] if _d == _DIGEST or _key.split(".")[0] not in _BUNDLED else ()):
            _from_old = _from_old or _file.startswith(_o + _os.sep)
            for _p in (() if _file else list(getattr(_sys.modules[_key], "__path__", None) or ())):
                _from_old = _from_old or str(_p).startswith(_o + _os.sep)
    if _from_old:
        continue
    if not _os.path.exists(_file) or (_key.split(".")[0] in _BUNDLED and not _file.startswith(_HERE + _os.sep)):
        del _sys.modules[_key]

from pythonfmu.enums import Fmi2Status
from pythonfmu.fmi2slave import Fmi2Slave

from crane_fmi.slave_base import TableSlave
from crane_fmi.tables.truck_crane import DEFAULT_EXPERIMENT, INPUT_BLOCK, INPUT_VRS, OUTPUT_BLOCK, TABLE
from truck_crane.parameters import ParameterError, resolve_parameters
from truck_crane.signals import INPUT_INDEX
from truck_crane.simulator import CraneSimulator

# Inside an FMU (pythonfmu wrote slavemodule.txt beside this file) the code must be the
# bundled copy: a missing bundle must not silently run a package installed on the host.
# (Refused at initialization: an exception here would crash the host in pythonfmu.)
_FOREIGN = ""
_FRESH = False
if _HERE and _os.path.isfile(_os.path.join(_HERE, "slavemodule.txt")):
    for _name in ('crane_fmi.slave_base', 'truck_crane.simulator'):
        _file = _os.path.abspath(getattr(_sys.modules.get(_name), "__file__", None) or "?")
        _ok = _file.startswith(_HERE + _os.sep)
        for _o in (_OLD if _name.split(".")[0] in _BUNDLED else ()):
            _ok = _ok or _file.startswith(_o + _os.sep)
        if not _ok:
            _FOREIGN = f"{_name} is not bundled in this FMU ({_HERE}); refusing the copy at {_file}"
        _FRESH = _FRESH or _file.startswith(_HERE + _os.sep)
    if _DIGEST and _FRESH and not _FOREIGN and _HERE not in _OLD:  # imported afresh from here
        _REGISTRY[_DIGEST] = tuple(_OLD) + (_HERE,)


class TruckCrane(TableSlave, Fmi2Slave):
    """18-coordinate truck-crane dynamics (Mijailovic), AD-16 parameters, drives, rope, supports."""

    variable_table = TABLE
    bundle_problem = _FOREIGN
    default_experiment_values = DEFAULT_EXPERIMENT

    # __init__ stays the mixin's (cheap: pythonfmu instantiates the class at build
    # time, and fmi2Reset re-creates the object, which is how reset works).
    simulator = None

    # ------------------------------------------------------------ life cycle
    def exit_initialization_mode(self):
        # The physics package validates first, so the host log carries its message
        # (parameter name, value and allowed range, including the ranges that
        # depend on other parameters); the mixin's own range check then passes.
        try:
            if not (self.failed or self._initialized or self._terminated):
                resolve_parameters(self.parameter_values())
        except ParameterError as exc:
            self.report_error(str(exc))
            return
        except BaseException as exc:  # never let anything reach the C wrapper
            self.report_error(f"parameter check failed: {type(exc).__name__}: {exc}")
            return
        super().exit_initialization_mode()

    def initialize_model(self, parameters):
        self.simulator = self._new_simulator(parameters)
        self.simulator.initialize(self.time)
        hoist_force = INPUT_VRS[INPUT_INDEX["hoist.force"]]
        if self.values[hoist_force] == 0.0:
            # force hoist mode: start from the static rope force unless the host set one
            self.values[hoist_force] = self.simulator.inputs[INPUT_INDEX["hoist.force"]]
        self.simulator.set_inputs(self.values[INPUT_BLOCK])
        self.values[OUTPUT_BLOCK] = self.simulator.outputs(copy=False)
        kernel = getattr(getattr(self.simulator.model, "eom", None), "name", "unknown")
        self.log(f"{self.instance_name}: initialized at t={self.time:g} s, {kernel} kernel, "
                 f"truck_crane from {_os.path.dirname(CraneSimulator.__init__.__code__.co_filename)}", Fmi2Status.ok)

    @staticmethod
    def _new_simulator(parameters):
        return CraneSimulator(parameters)

    def advance(self, time, step_size):
        # inputs and outputs are contiguous blocks of self.values: two slice copies
        sim = self.simulator
        sim.set_inputs(self.values[INPUT_BLOCK])
        sim.step(step_size)
        self.values[OUTPUT_BLOCK] = sim.outputs(copy=False)
        if sim.stop_event:        # held at an end stop (force-mode drive, two-blocking)
            self.log(f"{self.instance_name}: t={time + step_size:g} s: {sim.stop_event}", Fmi2Status.warning)

    def step_results_finite(self):
        return self.simulator.outputs_finite()     # the native step's flag: no scan

    # ------------------------------------------------------------ FMU state
    def get_model_state(self):
        return self.simulator.state_vector()

    def set_model_state(self, state):
        self.simulator.set_state_vector(state)
