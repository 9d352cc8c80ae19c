"""Piecewise-smooth models with a true deadband: regions, surfaces and their fields against the smooth
models they come from."""

import numpy as np
import pytest

from flutter_casadi import load_model
from flutter_casadi.model.library.basic import basic_deadband
from flutter_casadi.model.library.gimballed import gimballed_deadband
from flutter_casadi.model.stiffness import bilinear_freeplay, bilinear_freeplay_piece

DELTA = np.deg2rad(0.1)


@pytest.fixture(scope="module")
def basic():
    return basic_deadband()


def test_pieces_make_the_bilinear_law():
    alpha = np.linspace(-3, 3, 61) * DELTA
    pieces = np.select(
        [alpha > DELTA, alpha < -DELTA],
        [bilinear_freeplay_piece(alpha, 0.4, DELTA, 1), bilinear_freeplay_piece(alpha, 0.4, DELTA, -1)],
        bilinear_freeplay_piece(alpha, 0.4, DELTA, 0),
    )
    assert np.allclose(pieces, bilinear_freeplay(alpha, 0.4, DELTA), atol=1e-15)
    with pytest.raises(ValueError):
        bilinear_freeplay_piece(0.1, 1.0, DELTA, 2)


def test_regions_surfaces_and_neighbours(basic):
    p = basic.parameter_vector({"K_psi": 0.3})
    assert "eps_ratio" not in basic.params and basic.params["delta"] == pytest.approx(DELTA)
    for theta, region in [
        (-2 * DELTA, "below"),
        (0.0, "inside"),
        (0.5 * DELTA, "inside"),
        (2 * DELTA, "above"),
    ]:
        assert basic.region_of([theta, 0, 0, 0], p) == region
    assert basic.neighbour("inside", "upper") == "above" and basic.neighbour("inside", "lower") == "below"
    assert basic.neighbour("above", "upper") == "inside" and basic.neighbour("above", "lower") is None
    assert basic.boundaries("above") == ("upper",) and basic.boundaries("inside") == ("upper", "lower")
    assert np.allclose(basic.surface_values([2 * DELTA, 0, 0, 0], p), [DELTA, 3 * DELTA])
    assert np.array_equal(basic.normal("upper"), [1, 0, 0, 0])


def test_basic_regions_are_the_sharp_limit_of_the_smooth_model(basic):
    """Away from the corners the arctangent law differs from the bilinear one by at most K e."""
    smooth = load_model("basic-freeplay")
    ratio = 1e-9
    rng = np.random.default_rng(1)
    for _ in range(20):
        y = rng.normal(size=4) * [2 * DELTA, DELTA, 0.05, 0.05]
        if abs(abs(y[0]) - DELTA) < 0.05 * DELTA:
            continue
        params = {"K_psi": 0.3, "K_theta": 0.2}
        region = basic.region_of(y, basic.parameter_vector(params))
        f = basic.vector_field(region, y, basic.parameter_vector(params))
        g = smooth(y, smooth.parameter_vector({**params, "eps_ratio": ratio}))
        assert np.allclose(f, g, rtol=0, atol=0.2 * ratio * DELTA / smooth.params["I_n"])


@pytest.mark.parametrize("model", [basic_deadband, gimballed_deadband], ids=["basic", "gimballed"])
def test_field_is_continuous_across_each_surface_with_a_jump_of_stiffness(model):
    """f is continuous on theta = +-d; its Jacobian jumps by the structural stiffness alone."""
    pw = model()
    p = pw.parameter_vector()
    rng = np.random.default_rng(2)
    for surface in pw.surfaces:
        y = rng.normal(size=pw.n_states) * 1e-3
        k = pw.states.index(surface.state)
        y[k] = surface.side * pw.params["delta"]
        inner, outer = "inside", ("above" if surface.side > 0 else "below")
        f_in, f_out = pw.vector_field(inner, y, p), pw.vector_field(outer, y, p)
        assert np.allclose(f_in, f_out, rtol=1e-13, atol=1e-15)
        jump = np.asarray(pw.region(outer).model.jacobian(y, p)[0]) - np.asarray(
            pw.region(inner).model.jacobian(y, p)[0]
        )
        assert np.count_nonzero(np.abs(jump) > 1e-12 * np.abs(jump).max()) >= 1
        assert np.allclose(np.delete(jump, k, axis=1), 0, atol=1e-12)  # only the column of the freeplay state


def test_gimballed_outer_region_has_the_linear_models_jacobian():
    pw, linear = gimballed_deadband(), load_model("gimballed")
    p = pw.parameter_vector()
    y = np.full(18, 1e-3)
    y[8] = 3 * pw.params["delta"]
    A_out = np.asarray(pw.region("above").model.jacobian(y, p)[0])
    A_lin = np.asarray(linear.jacobian(y, linear.parameter_vector())[0])
    assert np.allclose(A_out, A_lin, rtol=1e-12, atol=1e-12)
    # continuous where the torsion meets the deadband edge
    e_p = np.eye(18)[8] * pw.params["delta"]
    assert np.allclose(pw.vector_field("above", e_p, p), pw.vector_field("inside", e_p, p), atol=1e-15)
