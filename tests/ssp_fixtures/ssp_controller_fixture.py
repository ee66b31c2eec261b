"""Test FMU: a PD position controller with direct feedthrough.

force = -(gain_position * (position - target - 0.001 * target_shift)
          + gain_velocity * velocity); ``target_shift`` is in millimetres so
that unit handling on connections can be tested.  It also echoes an
Integer and a Boolean input to outputs, for Integer/Boolean connections.
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

PARAMETER = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
DISCRETE_INPUT = dict(causality=Fmi2Causality.input, variability=Fmi2Variability.discrete)
DISCRETE_OUTPUT = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.discrete)


class SspController(Fmi2Slave):
    """PD controller: inputs position/velocity, output force (feedthrough)."""

    author = "truck-crane-fmu tests"
    description = "PD controller test FMU for the SSP runner"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.gain_position = 2.0
        self.gain_velocity = 1.0
        self.target = 0.0
        self.position = 0.0
        self.velocity = 0.0
        self.target_shift = 0.0
        self.plant_steps = 0
        self.plant_moving_forward = False
        for name in ("gain_position", "gain_velocity", "target"):
            self.register_variable(Real(name, **PARAMETER))
        for name in ("position", "velocity", "target_shift"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        self.register_variable(Integer("plant_steps", **DISCRETE_INPUT))
        self.register_variable(Boolean("plant_moving_forward", **DISCRETE_INPUT))
        self.register_variable(Real("force", causality=Fmi2Causality.output, getter=self._force))
        self.register_variable(Integer("steps_seen", getter=lambda: self.plant_steps, **DISCRETE_OUTPUT))
        self.register_variable(Boolean("forward_seen", getter=lambda: self.plant_moving_forward, **DISCRETE_OUTPUT))

    def _force(self):
        error = self.position - self.target - 0.001 * self.target_shift
        return -(self.gain_position * error + self.gain_velocity * self.velocity)

    def do_step(self, current_time, step_size):
        return True
