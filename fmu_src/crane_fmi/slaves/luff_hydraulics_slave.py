"""pythonfmu slave of the LuffHydraulics FMU (thin adapter over crane_parts.luff_hydraulics)."""
from crane_fmi.pythonfmu_compat import SOURCE_TREE as _fmu  # in an FMU: SLAVE_BOOTSTRAP

import numpy as np
from crane_fmi.slave_base import TableSlave   # first: it imports pythonfmu without its builder
from pythonfmu.fmi2slave import Fmi2Slave

from crane_fmi.tables.luff_hydraulics import PARAMETERS, TABLE
from crane_parts.luff_hydraulics import LuffHydraulics as LuffHydraulicsModel
from crane_parts.luff_hydraulics import LuffHydraulicsParameters

_FOREIGN = _fmu.check(("crane_fmi.slave_base", "crane_parts.luff_hydraulics"))


class LuffHydraulics(TableSlave, Fmi2Slave, metaclass=_fmu.metaclass):
    """Luffing cylinder with proportional 4/3 valve, chamber pressure dynamics and load holding."""

    variable_table = TABLE
    bundle_problem = _FOREIGN
    bundle_guard = _fmu.guard
    default_experiment_values = (0.0, 10.0, 1e-3)

    def initialize_model(self, parameters):
        fields = {field: parameters[name] for name, (field, *_rest) in PARAMETERS.items()}
        self.model = LuffHydraulicsModel(LuffHydraulicsParameters(**fields))
        self.i_in = self.indices(["cylinder.position", "cylinder.velocity", "valve.command", "fault.line_break"])
        self.i_out = self.indices(["cylinder.force", "coupling.force", "chamber.pressure_a", "chamber.pressure_b",
                                   "line.pressure_a", "pump.pressure", "pump.flow", "pump.power", "valve.flow",
                                   "valve.spool", "counterbalance.opening"])
        velocity = self.values[self.i_in[1]]
        self.state = self.model.initial_state(velocity)
        self._write_outputs(velocity)

    def _write_outputs(self, velocity):
        self.values[self.i_out] = self.model.outputs(self.state, velocity)

    def advance(self, time, step_size):
        position, velocity, command, line_break = self.values[self.i_in].tolist()
        self.state = self.model.step(self.state, position, velocity, command, step_size, line_break)
        self._write_outputs(velocity)

    def get_model_state(self):
        return self.state

    def set_model_state(self, state):
        if state.shape != self.state.shape:
            raise ValueError(f"model state has {state.size} numbers, expected {self.state.size}")
        if not np.isfinite(state).all():
            raise ValueError("model state holds non-finite numbers")
        self.model.check_state(state)
        self.state = state.copy()
