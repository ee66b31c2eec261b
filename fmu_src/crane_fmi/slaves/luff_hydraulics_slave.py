"""pythonfmu slave of the LuffHydraulics FMU (thin adapter over crane_parts.luff_hydraulics)."""
import importlib.util as _importlib_util
import os as _os
import sys as _sys

# Use the packages bundled with *this* FMU (crane_fmi/bundle_guard.py says which and
# why; it is loaded by its path, since crane_fmi may be another FMU's cached copy).
# (pythonfmu may re-run this file in a cached module whose __file__ is gone: the
# C wrapper puts the current resources folder first on sys.path.)
# Plain statements, no comprehensions: pythonfmu may run this code with separate
# global and local namespaces, and a comprehension would read an earlier run's globals.
_HERE = ""
for _d in (_sys.path[0], _os.path.dirname(_os.path.abspath(__file__))):
    if _os.path.isfile(_os.path.join(_d, _os.path.basename(__file__))):
        _HERE = _d
        break
_GUARD_FILE = _os.path.join(_HERE, "crane_fmi", "bundle_guard.py")  # in an FMU's resources/
if not _os.path.isfile(_GUARD_FILE):                                  # in the source tree
    _GUARD_FILE = _os.path.join(_os.path.dirname(_HERE), "bundle_guard.py")
_GUARD = None
if _os.path.isfile(_GUARD_FILE):
    _spec = _importlib_util.spec_from_file_location("_crane_bundle_guard", _GUARD_FILE)
    _guard_module = _importlib_util.module_from_spec(_spec)
    _spec.loader.exec_module(_guard_module)
    _GUARD = _guard_module.BundleGuard(_HERE)
    _GUARD.drop_foreign_modules()

import numpy as np
from crane_fmi.slave_base import TableSlave   # first: it imports pythonfmu without its builder
from pythonfmu.fmi2slave import Fmi2Slave

from crane_fmi.tables.luff_hydraulics import PARAMETERS, TABLE
from crane_parts.luff_hydraulics import LuffHydraulics as LuffHydraulicsModel
from crane_parts.luff_hydraulics import LuffHydraulicsParameters

_FOREIGN = (_GUARD.check(("crane_fmi.slave_base", "crane_parts.luff_hydraulics")) if _GUARD is not None
            else f"crane_fmi/bundle_guard.py is not bundled in this FMU ({_HERE})")


# in an FMU, one class per build, however often pythonfmu runs this file (bundle_guard.py)
_METACLASS = _guard_module.ReusedSlaveClass if _GUARD is not None and _GUARD.in_fmu else type


class LuffHydraulics(TableSlave, Fmi2Slave, metaclass=_METACLASS):
    """Luffing cylinder with proportional 4/3 valve, chamber pressure dynamics and load holding."""

    variable_table = TABLE
    bundle_problem = _FOREIGN
    bundle_guard = _GUARD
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
