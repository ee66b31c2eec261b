"""The RK4 sub-step bound against RK4's known stability region."""
import math

import numpy as np
import pytest

from truck_crane.linearize import rk4_amplification, rk4_step_limit


def test_real_and_imaginary_axis_limits():
    # classical RK4: the region meets the negative real axis at -2.7853 and the
    # imaginary axis at +-2 sqrt(2)
    assert rk4_step_limit([-1.0]) == pytest.approx(2.7853, rel=2e-3)
    assert rk4_step_limit([1j, -1j]) == pytest.approx(2 * math.sqrt(2), rel=2e-3)
    assert rk4_step_limit([-10.0, -1.0]) == pytest.approx(0.27853, rel=2e-3)


def test_growing_or_zero_modes_do_not_limit_the_step():
    assert rk4_step_limit([0.5, 0.0]) == math.inf
    assert rk4_step_limit([]) == math.inf


def test_limit_is_the_boundary_of_the_region():
    lam = complex(-178.0, 371.0)
    h = rk4_step_limit([lam])
    assert abs(rk4_amplification(0.99 * h * lam)) < 1.0 < abs(rk4_amplification(1.01 * h * lam))
    assert np.isfinite(h)
