"""Closed-form equilibria of the true-deadband basic model against the spec's values, the smooth
model and the linear model's Hopf points; boundary equilibria against the inside field's zero eigenvalue."""

import numpy as np
import pytest

from flutter_casadi import find_equilibrium, load_model
from flutter_casadi.equilibria.piecewise_affine import (
    affine_form,
    boundary_equilibria,
    piecewise_equilibria,
    region_equilibria,
)
from flutter_casadi.errors import ModelError
from flutter_casadi.model.library.basic import basic_deadband

HB1, HB2 = 0.0922022521, 0.2761061302  # the linear model's Hopf points at K_psi = 0.3 (spec)


@pytest.fixture(scope="module")
def model():
    return basic_deadband()


def test_outer_equilibria_match_the_spec_and_the_smooth_model(model):
    found = {e.region: e for e in piecewise_equilibria(model, {"K_psi": 0.3, "K_theta": 0.4})}
    assert set(found) == {"below", "inside", "above"}
    above = found["above"]
    assert np.rad2deg(above.state[:2]) == pytest.approx([0.1098845385, 0.0224572686], abs=2e-10)
    assert above.stable and not found["inside"].stable
    assert np.allclose(found["below"].state, -above.state, atol=1e-18)
    smooth = load_model("basic-freeplay")
    params = {"K_psi": 0.3, "K_theta": 0.4, "eps_ratio": 1e-6}
    y = find_equilibrium(smooth, params, above.state * 1.01)
    assert np.allclose(y, above.state, rtol=1e-9, atol=0)


def test_outer_eigenvalues_cross_at_the_linear_hopf_points(model):
    def abscissa(K):
        (above,) = [e for e in region_equilibria(model, {"K_psi": 0.3, "K_theta": K}) if e.region == "above"]
        return above.eigenvalues.real.max()

    for hopf in (HB1, HB2):
        assert abscissa(hopf - 1e-6) * abscissa(hopf + 1e-6) < 0
        assert abs(abscissa(hopf)) < 1e-7


def test_virtual_equilibria_are_not_admissible(model):
    at = {e.region: e for e in region_equilibria(model, {"K_psi": 0.3, "K_theta": 0.01})}
    assert not at["above"].admissible and at["above"].state[0] < 0  # the above field's rest point is inside
    assert [e.region for e in piecewise_equilibria(model, {"K_psi": 0.3, "K_theta": 0.01})] == ["inside"]


def test_boundary_equilibrium_in_airspeed_is_where_the_inside_stiffness_turns_singular(model):
    """theta_r = d solves A_r y = -b_r exactly when the inside field has a zero eigenvalue."""
    params = {"K_psi": 0.3, "K_theta": 0.4}
    found = boundary_equilibria(model, "V", (0.5, 30.0), params)
    assert [(b.region, b.surface) for b in found] == [("below", "lower"), ("above", "upper")]
    V = found[1].value
    assert found[0].value == pytest.approx(V, rel=1e-12)
    assert found[1].state[0] == pytest.approx(model.params["delta"], rel=1e-12)
    A, _ = affine_form(model.region("inside").model, model.parameter_vector({**params, "V": V}))
    assert np.min(np.abs(np.linalg.eigvals(A))) < 1e-8 * np.max(np.abs(np.linalg.eigvals(A)))
    before = [e.region for e in piecewise_equilibria(model, {**params, "V": V - 0.1})]
    after = [e.region for e in piecewise_equilibria(model, {**params, "V": V + 0.1})]
    assert before == ["below", "inside", "above"] and after == ["inside"]
    assert boundary_equilibria(model, "K_theta", (0.001, 1.0), {"K_psi": 0.3}) == []


def test_a_nonaffine_field_is_refused():
    with pytest.raises(ModelError, match="not affine"):
        affine_form(load_model("basic-freeplay"), load_model("basic-freeplay").parameter_vector())
