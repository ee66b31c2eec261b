"""pythonfmu slave of the CraneController FMU (thin adapter over crane_parts.crane_controller)."""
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
from crane_fmi.tables.crane_controller import PROFILE_POINTS, PROFILE_UNITS, TABLE
from crane_parts.crane_controller import CraneController as CraneControllerModel
from crane_parts.crane_controller import CraneControllerParameters, Profile

# Inside an FMU (pythonfmu wrote slavemodule.txt beside this file) the code must be the
# bundled copy: a missing bundle must not silently run a package installed on the host.
# (Refused at initialization: an exception here would crash the host in pythonfmu.)
_FOREIGN = ""
_FRESH = False
if _HERE and _os.path.isfile(_os.path.join(_HERE, "slavemodule.txt")):
    for _name in ('crane_fmi.slave_base', 'crane_parts.crane_controller'):
        _file = _os.path.abspath(getattr(_sys.modules.get(_name), "__file__", None) or "?")
        _ok = _file.startswith(_HERE + _os.sep)
        for _o in (_OLD if _name.split(".")[0] in _BUNDLED else ()):
            _ok = _ok or _file.startswith(_o + _os.sep)
        if not _ok:
            _FOREIGN = f"{_name} is not bundled in this FMU ({_HERE}); refusing the copy at {_file}"
        _FRESH = _FRESH or _file.startswith(_HERE + _os.sep)
    if _DIGEST and _FRESH and not _FOREIGN and _HERE not in _OLD:  # imported afresh from here
        _REGISTRY[_DIGEST] = tuple(_OLD) + (_HERE,)

_OUTPUTS = ["hoist.speed_cmd", "luff.speed_cmd", "slew.speed_cmd", "telescope.speed_cmd",
            "valve.command", "limiter.active", "limiter.factor", "limiter.min_support_fraction",
            "luff.angle_reference"]


class CraneController(TableSlave, Fmi2Slave):
    """Operator command profiles, luff-angle PI, slew-speed control and load-moment limiter."""

    variable_table = TABLE
    bundle_problem = _FOREIGN
    default_experiment_values = (0.0, 20.0, 1e-2)

    def initialize_model(self, p):
        profiles = {
            command: Profile([p[f"{command}.profile_t{k + 1}"] for k in range(PROFILE_POINTS)],
                             [p[f"{command}.profile_v{k + 1}"] for k in range(PROFILE_POINTS)])
            for command in PROFILE_UNITS}
        self.model = CraneControllerModel(CraneControllerParameters(
            profiles=profiles, luff_output_mode=p["luff.output_mode"],
            luff_kp=p["luff.kp"], luff_ki=p["luff.ki"], luff_max_speed=p["luff.max_speed"],
            slew_kp=p["slew.kp"], slew_max_acceleration=p["slew.max_acceleration"],
            limiter_enabled=p["limiter.enabled"],
            limiter_threshold_fraction=p["limiter.threshold_fraction"],
            limiter_ramp_time=p["limiter.ramp_time"],
            limiter_dynamic_allowance=p["limiter.dynamic_allowance"],
            limiter_release_margin=p["limiter.release_margin"],
            limiter_release_filter_time=p["limiter.release_filter_time"]))
        self.i_angle, self.i_rate = self.indices(["luff.angle", "slew.rate"]).tolist()
        self.i_supports = self.indices([f"S{i}.force" for i in range(4)])
        self.i_out = self.indices(_OUTPUTS)
        self.state = self.model.initial_state()
        # outputs at the start time: one zero-length update
        self._update(self.time, 0.0)

    def _update(self, time, step_size):
        v = self.values
        self.state, c = self.model.update(self.state, time, step_size, v[self.i_angle], v[self.i_rate],
                                          v[self.i_supports])
        v[self.i_out] = (c.hoist_speed, c.luff_speed, c.slew_speed, c.telescope_speed, c.valve_command,
                         float(c.limiter_active), c.limiter_factor, c.min_support_fraction, c.luff_reference)

    def advance(self, time, step_size):
        self._update(time, step_size)

    def get_model_state(self):
        return self.state

    def set_model_state(self, state):
        if state.shape != self.state.shape:
            raise ValueError(f"model state has {state.size} numbers, expected {self.state.size}")
        # the filtered support fraction (last) is NaN until the limiter first trips
        if not (np.isfinite(state[:-1]).all() and not np.isinf(state[-1])):
            raise ValueError("model state holds non-finite numbers")
        self.state = state.copy()
