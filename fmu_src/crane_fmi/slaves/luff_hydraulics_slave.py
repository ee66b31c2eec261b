"""pythonfmu slave of the LuffHydraulics FMU (thin adapter over crane_parts.luff_hydraulics)."""
import os as _os
import sys as _sys

# Use the packages bundled with *this* FMU: drop cached project modules that were
# imported from another FMU's resources or whose files are gone (fmpy deletes
# extracted FMUs).  pythonfmu is exempt: it is imported completely.
# (pythonfmu may re-run this file in a cached module whose __file__ is gone: the
# C wrapper puts the current resources folder first on sys.path.)
_HERE = next((d for d in (_sys.path[0], _os.path.dirname(_os.path.abspath(__file__)))
              if _os.path.isfile(_os.path.join(d, _os.path.basename(__file__)))), "")
_BUNDLED = {n for n in (_os.listdir(_HERE) if _HERE else ()) if n != "pythonfmu"
            and _os.path.isfile(_os.path.join(_HERE, n, "__init__.py"))}
for _key in [k for k in _sys.modules if k.split(".")[0] in _BUNDLED | {"crane_fmi", "crane_parts", "truck_crane"}]:
    _file = getattr(_sys.modules[_key], "__file__", None) or ""
    if not _os.path.exists(_file) or (_key.split(".")[0] in _BUNDLED and not _file.startswith(_HERE + _os.sep)):
        del _sys.modules[_key]

from pythonfmu.fmi2slave import Fmi2Slave

from crane_fmi.slave_base import TableSlave
from crane_fmi.tables.luff_hydraulics import PARAMETERS, TABLE
from crane_parts.luff_hydraulics import LuffHydraulics as LuffHydraulicsModel
from crane_parts.luff_hydraulics import LuffHydraulicsParameters


class LuffHydraulics(TableSlave, Fmi2Slave):
    """Luffing cylinder with proportional 4/3 valve, chamber pressure dynamics and load holding."""

    variable_table = TABLE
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
        self.state = state
