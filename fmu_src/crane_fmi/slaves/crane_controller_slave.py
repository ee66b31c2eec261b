"""pythonfmu slave of the CraneController FMU (thin adapter over crane_parts.crane_controller)."""
from crane_fmi.pythonfmu_compat import SOURCE_TREE as _fmu  # in an FMU: SLAVE_BOOTSTRAP

import numpy as np
from crane_fmi.slave_base import TableSlave   # first: it imports pythonfmu without its builder
from pythonfmu.fmi2slave import Fmi2Slave

from crane_fmi.tables.crane_controller import PROFILE_POINTS, PROFILE_UNITS, TABLE
from crane_parts.crane_controller import CraneController as CraneControllerModel
from crane_parts.crane_controller import CraneControllerParameters, Profile

_FOREIGN = _fmu.check(("crane_fmi.slave_base", "crane_parts.crane_controller"))

_OUTPUTS = ["hoist.speed_cmd", "luff.speed_cmd", "slew.speed_cmd", "telescope.speed_cmd",
            "valve.command", "limiter.active", "limiter.factor", "limiter.min_support_fraction",
            "luff.angle_reference"]


class CraneController(TableSlave, Fmi2Slave, metaclass=_fmu.metaclass):
    """Operator command profiles, luff-angle PI, slew-speed control and load-moment limiter."""

    variable_table = TABLE
    bundle_problem = _FOREIGN
    bundle_guard = _fmu.guard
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
