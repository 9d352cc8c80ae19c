"""The convergence study's rates, and its sectioned smooth model against the plain one."""

import numpy as np
import pytest

from flutter_casadi.model.library.basic import basic_freeplay
from flutter_casadi.model.piecewise import deadband_model
from flutter_casadi.studies.deadband_convergence import observed_rates


def test_observed_rates_of_a_power_law():
    r = np.array([1e-2, 1e-3, 1e-4])
    assert observed_rates(r, 3 * r**2) == pytest.approx([2.0, 2.0])
    assert observed_rates(r, -5 * r) == pytest.approx([1.0, 1.0])


def test_sectioned_smooth_model_has_the_smooth_field_everywhere():
    smooth = basic_freeplay()
    sectioned = deadband_model("smooth-sectioned", lambda side: smooth, "theta", "delta")
    p = smooth.parameter_vector({"eps_ratio": 1e-3})
    for theta in (-0.003, 0.0, 0.001, 0.003):
        y = [theta, 1e-4, 0.01, -0.01]
        assert np.array_equal(sectioned.vector_field(sectioned.region_of(y, p), y, p), smooth(y, p))
