"""Saltation matrices and the monodromy of piecewise orbits: the general formula on a discontinuous
relay oscillator, the identity on the continuous deadband, both against finite differences of the
event-located flow and (for the affine deadband regions) matrix exponentials."""

import numpy as np
import pytest
from scipy.linalg import expm
from support import DEADBAND_LCO_PARAMS, deadband_lco

from flutter_casadi import Model
from flutter_casadi.equilibria.piecewise_affine import affine_form
from flutter_casadi.model.piecewise import PiecewiseModel, Region, SwitchingSurface
from flutter_casadi.simulation.piecewise import EventDrivenSimulator, periodic_orbit
from flutter_casadi.simulation.saltation import (
    finite_difference_monodromy,
    saltation_matrix,
    saltation_monodromy,
    segment_factors,
)


def test_saltation_maps_the_field_across_and_keeps_the_surface():
    rng = np.random.default_rng(3)
    f_minus, f_plus, n = rng.normal(size=(3, 5))
    S = saltation_matrix(f_minus, f_plus, n)
    assert np.allclose(S @ f_minus, f_plus, atol=1e-13)
    tangent = rng.normal(size=5)
    tangent -= (n @ tangent) / (n @ n) * n
    assert np.allclose(S @ tangent, tangent, atol=1e-13)
    assert np.array_equal(saltation_matrix(f_minus, f_minus, n), np.eye(5))


def relay_oscillator(zeta=0.05, c=1.0) -> PiecewiseModel:
    """x'' + 2 zeta x' + x = c sign(x'): a discontinuous field on v = 0 with a stable limit cycle."""

    def region(sign):
        def rhs(y, p):
            return [y[1], -2 * p["zeta"] * y[1] - y[0] + sign * p["c"]]

        return Model(
            name=f"relay{sign:+d}", states=["x", "v"], params={"zeta": zeta, "c": c, "v0": 0.0}, rhs=rhs
        )

    return PiecewiseModel(
        "relay", [Region("up", region(1), {"s": 1}), Region("down", region(-1), {"s": -1})],
        [SwitchingSurface("s", "v", "v0", 1)],
    )  # fmt: skip


def test_discontinuous_field_multipliers_match_finite_differences():
    relay = relay_oscillator()
    sim = EventDrivenSimulator(relay, generated_c=False)
    orbit = periodic_orbit(relay, None, [3.0, 0.0], transient=60.0, surface="s", direction=-1, simulator=sim)
    assert orbit.regions == ("down", "up")
    salt = [f for f in segment_factors(sim, orbit)[1::2]]
    assert all(np.abs(S - np.eye(2)).max() > 0.1 for S in salt)  # the field jumps: S is not I
    mu = np.sort(np.abs(np.linalg.eigvals(saltation_monodromy(sim, orbit))))
    _, F = finite_difference_monodromy(sim, orbit, 1e-5)
    nu = np.sort(np.abs(np.linalg.eigvals(F)))
    assert mu == pytest.approx(nu, abs=1e-6)
    assert mu[1] == pytest.approx(1.0, abs=1e-9) and mu[0] < 1  # trivial, and the stable one
    # without the saltation the nontrivial multiplier is wrong
    plain = segment_factors(sim, orbit)[2] @ segment_factors(sim, orbit)[0]
    assert np.abs(np.sort(np.abs(np.linalg.eigvals(plain))) - mu).max() > 1e-2


@pytest.fixture(scope="module")
def deadband_orbit():
    model, sim, orbit = deadband_lco()
    return model, DEADBAND_LCO_PARAMS, sim, orbit


def test_deadband_saltation_is_the_identity_and_multipliers_match(deadband_orbit):
    model, params, sim, orbit = deadband_orbit
    factors = segment_factors(sim, orbit)
    for S in factors[1::2]:
        assert np.abs(S - np.eye(4)).max() < 1e-11  # continuous field: S = I up to the crossing's rounding
    M = saltation_monodromy(sim, orbit)
    p = model.parameter_vector(params)
    exact = np.eye(4)
    for region, duration in zip(orbit.regions, orbit.durations, strict=True):
        exact = expm(affine_form(model.region(region).model, p)[0] * duration) @ exact
    assert np.allclose(M, exact, rtol=0, atol=1e-9 * np.abs(exact).max())
    mu = np.sort_complex(np.linalg.eigvals(M))
    _, F = finite_difference_monodromy(sim, orbit, 1e-5)
    assert np.abs(np.sort_complex(np.linalg.eigvals(F)) - mu).max() < 1e-8
    assert np.min(np.abs(mu - 1)) < 1e-9  # the trivial multiplier
    assert np.sort(np.abs(mu))[-2] < 1  # the LCO is stable (as on the reference branch)
