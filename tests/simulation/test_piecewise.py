"""Event-driven simulation of the true-deadband basic model: its periodic orbit against the exact
flows of the affine regions (matrix exponentials) and the smooth model's reference branch."""

import numpy as np
import pytest
from scipy.linalg import expm
from support import DEADBAND_LCO_PARAMS as PARAMS
from support import deadband_lco

from flutter_casadi.equilibria.piecewise_affine import affine_form


@pytest.fixture(scope="module")
def lco():
    return deadband_lco()


@pytest.fixture(scope="module")
def model(lco):
    return lco[0]


@pytest.fixture(scope="module")
def orbit(lco):
    return lco[1], lco[2]


def exact_flow(model, region, y0, t):
    """The affine region's flow in closed form: y(t) = e^(A t) (y0 - y*) + y*, y* = -A^-1 b."""
    A, b = affine_form(model.region(region).model, model.parameter_vector(PARAMS))
    star = np.linalg.solve(A, -b)
    return expm(A * t) @ (y0 - star) + star


def test_orbit_signature_and_crossings(model, orbit):
    _, o = orbit
    assert o.regions == ("inside", "above") and o.surfaces == ("upper", "upper")
    assert o.durations.sum() == pytest.approx(o.period, rel=1e-14)
    assert o.closure < 1e-14
    delta = model.params["delta"]
    assert np.allclose(o.crossing_states[:, 0], delta, rtol=1e-13, atol=0)
    assert o.crossing_states[0, 2] > 0 > o.crossing_states[1, 2]  # up out of the deadband, down into it


def test_orbit_segments_match_the_exact_affine_flows(model, orbit):
    _, o = orbit
    y = o.state
    for region, duration, end in zip(o.regions, o.durations, o.crossing_states, strict=True):
        y = exact_flow(model, region, y, duration)
        assert np.allclose(y, end, rtol=0, atol=1e-10 * np.abs(o.crossing_states).max(axis=0).max())
        y = end
    assert y[0] == pytest.approx(model.params["delta"], rel=1e-12)


def test_orbit_is_the_sharp_limit_of_the_smooth_reference(orbit):
    """The established code's e/d = 1e-4 orbit at K_theta = 0.15 (period, theta extremes): the true
    deadband differs by O(e/d)."""
    _, o = orbit
    assert o.period == pytest.approx(0.3561623551, rel=1e-7)
    lo, hi = np.rad2deg(o.extremes["theta"])
    assert (lo, hi) == pytest.approx((0.076645212, 0.175694146), rel=1e-6)


def test_run_restarts_in_the_region_across_each_surface(model, orbit):
    sim, o = orbit
    run = sim.run(o.state, (0.0, 3 * o.period), "inside")
    assert [c.after for c in run.crossings][:4] == ["above", "inside", "above", "inside"]
    for c in run.crossings:
        assert model.neighbour(c.before, c.surface) == c.after
    assert np.allclose(run.end, o.state, rtol=0, atol=1e-9 * np.abs(o.state).max())
