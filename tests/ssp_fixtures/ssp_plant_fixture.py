"""Test FMU: a mass-spring-damper driven by a force (exact zero-order-hold step).

m x'' = -k x - c x' + F.  Over a step the force is held constant and the
state is advanced with the matrix exponential, so the FMU adds no
integration error: in a coupled run only the coupling error remains.
"""

import numpy as np
from scipy.linalg import expm

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

PARAMETER = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)


class SspPlant(Fmi2Slave):
    """Mass-spring-damper with outputs position, velocity, step count and direction."""

    author = "truck-crane-fmu tests"
    description = "mass-spring-damper test plant for the SSP runner"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mass = 1.0
        self.stiffness = 4.0
        self.damping = 0.4
        self.position_start = 1.0
        self.velocity_start = 0.0
        self.force = 0.0
        self._state = None
        self._steps = 0
        for name in ("mass", "stiffness", "damping", "position_start", "velocity_start"):
            self.register_variable(Real(name, **PARAMETER))
        self.register_variable(Real("force", causality=Fmi2Causality.input))
        self.register_variable(Real("position", causality=Fmi2Causality.output, getter=lambda: self._current()[0]))
        self.register_variable(Real("velocity", causality=Fmi2Causality.output, getter=lambda: self._current()[1]))
        self.register_variable(Integer("step_count", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete, getter=lambda: self._steps))
        self.register_variable(Boolean("moving_forward", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete,
                                       getter=lambda: bool(self._current()[1] > 0.0)))

    def _current(self):
        if self._state is None:
            return np.array([self.position_start, self.velocity_start])
        return self._state

    def exit_initialization_mode(self):
        self._state = np.array([self.position_start, self.velocity_start], dtype=float)

    def do_step(self, current_time, step_size):
        augmented = np.zeros((3, 3))
        augmented[0, 1] = 1.0
        augmented[1, :] = [-self.stiffness / self.mass, -self.damping / self.mass, 1.0 / self.mass]
        transition = expm(augmented * step_size)
        self._state = transition[:2, :2] @ self._state + transition[:2, 2] * self.force
        self._steps += 1
        return True
