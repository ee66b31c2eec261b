"""pythonfmu slave of the LuffHydraulics FMU (thin adapter over crane_parts.luff_hydraulics)."""
import os as _os
import sys as _sys

# Use the packages bundled with *this* FMU: drop cached project modules that were
# imported from another FMU's resources or whose files are gone (fmpy deletes
# extracted FMUs).  pythonfmu is exempt: it is imported completely.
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
    if _n != "pythonfmu" and _os.path.isfile(_os.path.join(_HERE, _n, "__init__.py")):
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

import numpy as np
from pythonfmu.fmi2slave import Fmi2Slave

from crane_fmi.slave_base import TableSlave
from crane_fmi.tables.luff_hydraulics import PARAMETERS, TABLE
from crane_parts.luff_hydraulics import LuffHydraulics as LuffHydraulicsModel
from crane_parts.luff_hydraulics import LuffHydraulicsParameters

# Inside an FMU (pythonfmu wrote slavemodule.txt beside this file) the code must be the
# bundled copy: a missing bundle must not silently run a package installed on the host.
# (Refused at initialization: an exception here would crash the host in pythonfmu.)
_FOREIGN = ""
_FRESH = False
if _HERE and _os.path.isfile(_os.path.join(_HERE, "slavemodule.txt")):
    for _name in ('crane_fmi.slave_base', 'crane_parts.luff_hydraulics'):
        _file = _os.path.abspath(getattr(_sys.modules.get(_name), "__file__", None) or "?")
        _ok = _file.startswith(_HERE + _os.sep)
        for _o in (_OLD if _name.split(".")[0] in _BUNDLED else ()):
            _ok = _ok or _file.startswith(_o + _os.sep)
        if not _ok:
            _FOREIGN = f"{_name} is not bundled in this FMU ({_HERE}); refusing the copy at {_file}"
        _FRESH = _FRESH or _file.startswith(_HERE + _os.sep)
    if _DIGEST and _FRESH and not _FOREIGN and _HERE not in _OLD:  # imported afresh from here
        _REGISTRY[_DIGEST] = tuple(_OLD) + (_HERE,)


class LuffHydraulics(TableSlave, Fmi2Slave):
    """Luffing cylinder with proportional 4/3 valve, chamber pressure dynamics and load holding."""

    variable_table = TABLE
    bundle_problem = _FOREIGN
    default_experiment_values = (0.0, 10.0, 1e-3)

    def initialize_model(self, parameters):
        fields = {field: parameters[name] for name, (field, *_rest) in PARAMETERS.items()}
        self.model = LuffHydraulicsModel(LuffHydraulicsParameters(**fields))
        self.i_in = self.indices(["cylinder.position", "cylinder.velocity", "valve.command"])
        self.i_out = self.indices(["cylinder.force", "chamber.pressure_a", "chamber.pressure_b",
                                   "valve.flow", "valve.spool"])
        velocity = self.values[self.i_in[1]]
        self.state = self.model.initial_state(velocity)
        self._write_outputs(velocity)

    def _write_outputs(self, velocity):
        s = self.state
        self.values[self.i_out] = (self.model.force(s, velocity), s[1], s[2],
                                   self.model.valve_flow(s), s[0])

    def advance(self, time, step_size):
        position, velocity, command = self.values[self.i_in].tolist()
        self.state = self.model.step(self.state, position, velocity, command, step_size)
        self._write_outputs(velocity)

    def get_model_state(self):
        return self.state

    def set_model_state(self, state):
        if state.shape != self.state.shape:
            raise ValueError(f"model state has {state.size} numbers, expected {self.state.size}")
        if not np.isfinite(state).all():
            raise ValueError("model state holds non-finite numbers")
        self.state = state.copy()
