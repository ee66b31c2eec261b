"""pythonfmu slave of the CraneController FMU (thin adapter over crane_parts.crane_controller)."""
from crane_fmi.pythonfmu_compat import SOURCE_TREE as _fmu  # in an FMU: SLAVE_BOOTSTRAP

import numpy as np
from crane_fmi.slave_base import TableSlave   # first: it imports pythonfmu without its builder
from pythonfmu.fmi2slave import Fmi2Slave

from crane_fmi.tables.crane_controller import PROFILE_POINTS, PROFILE_UNITS, TABLE
from crane_parts.crane_controller import CraneController as CraneControllerModel
from crane_parts.crane_controller import CraneControllerParameters, Profile

_FOREIGN = _fmu.check(("crane_fmi.slave_base", "crane_parts.crane_controller"))

#: FMU parameter -> CraneControllerParameters field (the profiles aside)
_PARAMETERS = {
    "luff.output_mode": "luff_output_mode", "luff.kp": "luff_kp", "luff.ki": "luff_ki",
    "luff.max_speed": "luff_max_speed", "slew.kp": "slew_kp", "slew.max_acceleration": "slew_max_acceleration",
    "limiter.enabled": "limiter_enabled", "limiter.ramp_time": "limiter_ramp_time",
    "limiter.support_mode": "limiter_support_mode", "limiter.warning_level": "limiter_warning_level",
    "limiter.cutoff_level": "limiter_cutoff_level", "limiter.cutoff_hysteresis": "limiter_cutoff_hysteresis",
    "limiter.slowdown": "limiter_slowdown", "limiter.load_filter_time": "limiter_load_filter_time",
    "limiter.hook_mass": "limiter_hook_mass", "limiter.gravity": "limiter_gravity",
    "limiter.stability_guard": "limiter_stability_guard",
    "limiter.threshold_fraction": "limiter_threshold_fraction",
    "limiter.dynamic_allowance": "limiter_dynamic_allowance", "limiter.release_margin": "limiter_release_margin",
    "limiter.release_filter_time": "limiter_release_filter_time"}
_INPUTS = ["luff.angle", "slew.rate", "S0.force", "S1.force", "S2.force", "S3.force", "slew.angle", "boom.length",
           "rope.force"]
#: FMU output -> ControllerCommands field
_OUTPUTS = {
    "hoist.speed_cmd": "hoist_speed", "luff.speed_cmd": "luff_speed", "slew.speed_cmd": "slew_speed",
    "telescope.speed_cmd": "telescope_speed", "valve.command": "valve_command",
    "limiter.utilization": "utilization", "limiter.load": "measured_load", "limiter.rated_load": "rated_load",
    "limiter.radius": "radius", "limiter.factor": "limiter_factor",
    "limiter.min_support_fraction": "min_support_fraction", "luff.angle_reference": "luff_reference",
    "limiter.warning": "warning", "limiter.cutoff": "cutoff", "limiter.stability_trip": "stability_trip",
    "limiter.active": "limiter_active"}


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
            profiles=profiles, **{field: p[name] for name, field in _PARAMETERS.items()}))
        self.i_in = self.indices(_INPUTS)
        self.i_out = self.indices(list(_OUTPUTS))
        self.state = self.model.initial_state()
        # outputs at the start time: one zero-length update
        self._update(self.time, 0.0)

    def _update(self, time, step_size):
        v = self.values
        angle, rate, s0, s1, s2, s3, slew, length, rope = v[self.i_in].tolist()
        self.state, c = self.model.update(self.state, time, step_size, angle, rate, [s0, s1, s2, s3], slew,
                                          length, rope)
        v[self.i_out] = [float(getattr(c, field)) for field in _OUTPUTS.values()]

    def advance(self, time, step_size):
        self._update(time, step_size)

    def get_model_state(self):
        return self.state

    def set_model_state(self, state):
        if state.shape != self.state.shape:
            raise ValueError(f"model state has {state.size} numbers, expected {self.state.size}")
        # the two low-pass filters (support fraction, rope force) are NaN until their first step
        unseeded = np.zeros(state.shape, dtype=bool)
        unseeded[[4, 5]] = np.isnan(state[[4, 5]])
        if not np.isfinite(state[~unseeded]).all():
            raise ValueError("model state holds non-finite numbers")
        self.state = state.copy()
