"""Linear analysis: modes, tracked sweeps, located crossings, stability maps, against independent values."""

from __future__ import annotations

import casadi as ca
import matplotlib
import numpy as np
import pytest
from support import model_fixture

from flutter_casadi import linear
from flutter_casadi.errors import InputError
from flutter_casadi.model.library.basic import aerodynamic_integrals
from flutter_casadi.model.ode import second_order

matplotlib.use("Agg")

# basic-model.md check values (an independent continuation code)
PITCHFORK = 0.0359815444
HB1, OMEGA1 = 0.0922022521, 14.568737
HB2, OMEGA2 = 0.2761061302, 26.996889
HB_KPSI02, OMEGA_KPSI02 = 0.3182342685, 23.796441

model = model_fixture("basic")


@pytest.fixture(scope="module")
def ktheta_sweep(model):
    return linear.sweep(model, "K_theta", np.linspace(0.0, 0.5, 51), {"K_psi": 0.3})


def test_crossings_at_kpsi_03(ktheta_sweep):
    found = [(c.type, c.value, c.omega) for c in ktheta_sweep.crossings()]
    assert [t for t, _, _ in found] == ["divergence", "hopf", "hopf"]
    (_, bp, w0), (_, h1, w1), (_, h2, w2) = found
    assert bp == pytest.approx(PITCHFORK, abs=1e-8) and w0 == 0.0
    assert h1 == pytest.approx(HB1, abs=1e-8) and w1 == pytest.approx(OMEGA1, abs=1e-6)
    assert h2 == pytest.approx(HB2, abs=1e-8) and w2 == pytest.approx(OMEGA2, abs=1e-6)
    # with growing K_theta: the real root leaves the right half-plane at the pitchfork, the whirl
    # pair enters it at HB1 (flutter between HB1 and HB2) and leaves it at HB2
    directions = [c.direction for c in ktheta_sweep.crossings()]
    assert directions == [-1, 1, -1]


def test_pitchfork_is_where_the_static_stiffness_is_singular(model):
    # det(K_structural - K_aero) = (K_theta - s)(K_psi - s) + b^2 = 0, s = q a A1', b = q A2'
    c = aerodynamic_integrals(model.params)
    s, b = c["q"] * model.params["a"] * c["A1p"], c["q"] * c["A2p"]
    closed_form = s - b**2 / (0.3 - s)
    crossing = linear.sweep(model, "K_theta", [0.03, 0.04], {"K_psi": 0.3}).crossings()
    assert len(crossing) == 1 and crossing[0].type == "divergence"
    assert crossing[0].value == pytest.approx(closed_form, abs=1e-12)


def test_single_hopf_at_kpsi_02(model):
    found = linear.sweep(model, "K_theta", np.linspace(0.0, 0.5, 51), {"K_psi": 0.2}).crossings()
    hopf = [c for c in found if c.type == "hopf"]
    assert len(hopf) == 1
    assert hopf[0].value == pytest.approx(HB_KPSI02, abs=1e-8)
    assert hopf[0].omega == pytest.approx(OMEGA_KPSI02, abs=1e-6)


def _two_dof(m1, m2, k1, k2, alpha, beta):
    """x1 on spring k1 to ground, x2 on spring k2 to x1; proportional damping C = alpha M + beta K."""
    M = np.diag([m1, m2])
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    C = alpha * M + beta * K
    model = second_order(
        "two_dof", ["x1", "x2"], {}, lambda p: ca.SX(M), lambda p: ca.SX(C), lambda p: ca.SX(K)
    )
    return model, M, K


def test_closed_form_two_dof_oscillator():
    m1, m2, k1, k2, alpha, beta = 2.0, 1.0, 30.0, 10.0, 0.3, 0.004
    model, M, K = _two_dof(m1, m2, k1, k2, alpha, beta)
    # undamped: det(K - w^2 M) = 0, a quadratic in w^2
    a, b, c = m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2
    w2 = np.array([(-b - np.sqrt(b * b - 4 * a * c)) / (2 * a), (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)])
    omega = np.sqrt(w2)
    zeta = (alpha / omega + beta * omega) / 2  # proportional damping: modes stay the undamped ones
    md = linear.modes(model)
    upper = md.eigenvalues.imag > 0
    assert upper.sum() == 2
    np.testing.assert_allclose(md.frequency[upper], omega, rtol=0, atol=1e-12)
    np.testing.assert_allclose(md.damping[upper], zeta, rtol=0, atol=1e-12)
    # mode shapes: x1/x2 = (k2 - w^2 m2)/k2 ... here as (k2)/(k1 + k2 - w^2 m1), real: phase 0 or 180
    for k, w in zip(np.flatnonzero(upper), w2, strict=True):
        ratio = k2 / (k1 + k2 - w * m1)  # x1 / x2
        expected = np.array([ratio, 1.0]) / max(abs(ratio), 1.0)
        expected = expected / expected[np.argmax(np.abs(expected))]
        np.testing.assert_allclose(md.vectors[:2, k], expected, atol=1e-12)
        amp, phase = md.shape(k)
        assert np.all(np.isclose(phase[:2], 0, atol=1e-9) | np.isclose(np.abs(phase[:2]), 180, atol=1e-9))
        assert amp[:2].max() == 1.0


def test_modes_normalisation_and_damping_of_zero(model):
    params = {"K_psi": 0.3, "K_theta": 0.2}
    md = linear.modes(model, params)
    J = model.jacobian(np.zeros(4), model.parameter_vector(params))[0].full()
    for k in range(4):
        i = np.argmax(np.abs(md.vectors[:2, k]))
        assert md.vectors[i, k] == 1.0 + 0.0j
        np.testing.assert_allclose(J @ md.vectors[:, k], md.eigenvalues[k] * md.vectors[:, k], atol=1e-10)
    # a free mass has lambda = 0: damping ratio undefined
    free = second_order("free", ["x"], {}, lambda p: ca.SX(1), lambda p: ca.SX(1), lambda p: ca.SX(0))
    z = linear.modes(free)
    assert np.isnan(z.damping[z.eigenvalues == 0]).all()


def test_tracking_keeps_identity_where_frequencies_cross():
    # two uncoupled oscillators: x1 fixed at k = 4 (omega 2), x2 with stiffness p swept 1 -> 9
    c1, c2 = 0.2, 0.2  # equal damping: the eigenvalues coincide at p = 4
    model = second_order(
        "crossing",
        ["x1", "x2"],
        {"p": 1.0},
        lambda p: ca.SX.eye(2),
        lambda p: ca.SX(np.diag([c1, c2])),
        lambda p: ca.diag(ca.vertcat(4.0, p["p"])),
    )
    values = np.linspace(1.0, 9.0, 33)
    s = linear.sweep(model, "p", values)
    assert sorted(s.mode_names) == ["x1", "x2"]
    i1, i2 = s.mode_names.index("x1"), s.mode_names.index("x2")
    np.testing.assert_allclose(s.eigenvalues[:, i1], -c1 / 2 + 1j * np.sqrt(4 - c1**2 / 4), atol=1e-12)
    np.testing.assert_allclose(s.eigenvalues[:, i2], -c2 / 2 + 1j * np.sqrt(values - c2**2 / 4), atol=1e-12)
    # sorting by frequency would have swapped them: x1 is the upper mode before p = 4, the lower after
    assert s.frequency[0, i1] > s.frequency[0, i2] and s.frequency[-1, i1] < s.frequency[-1, i2]
    assert linear.sweep(model, "p", values, include_conjugates=True).eigenvalues.shape == (33, 4)


@pytest.fixture(scope="module")
def smap(model):
    grid = np.linspace(0.0, 0.5, 11)
    grid[6] = 0.3
    return linear.stability_map(model, "K_theta", grid, "K_psi", grid)


def test_stability_map_boundaries_on_the_sweep_crossings(smap, ktheta_sweep):
    on_row = {"hopf": [], "divergence": []}
    for b in smap.boundaries:
        on_row[b.type] += [(x, w) for x, y, w in zip(b.x, b.y, b.omega, strict=True) if y == 0.3]
    hopf = sorted(on_row["hopf"])
    assert len(hopf) == 2 and len(on_row["divergence"]) == 1
    sweep_hopf = [c for c in ktheta_sweep.crossings() if c.type == "hopf"]
    for (x, w), c in zip(hopf, sweep_hopf, strict=True):
        assert x == pytest.approx(c.value, abs=1e-8) and w == pytest.approx(c.omega, abs=1e-8)
    assert on_row["divergence"][0][0] == pytest.approx(PITCHFORK, abs=1e-8)


def test_stability_map_is_symmetric_hopf_bulge(smap):
    for kind in ("hopf", "divergence"):
        pts = np.concatenate([np.c_[b.x, b.y] for b in smap.boundaries if b.type == kind])
        assert len(pts) >= 5
        for x, y in pts:  # each point's mirror about K_theta = K_psi is a boundary point too
            assert np.min(np.hypot(pts[:, 0] - y, pts[:, 1] - x)) < 1e-9
    codes = smap.codes
    np.testing.assert_array_equal(codes, codes.T)
    assert {0, 1, 2} <= set(np.unique(codes).tolist())
    i015, i03 = (int(np.argmin(np.abs(smap.x_values - v))) for v in (0.15, 0.3))
    assert codes[i015, i015] == 1  # inside the bulge: oscillatory
    assert codes[i03, 0] == 2  # K_theta = 0: divergence
    assert codes[-1, -1] == 0


def test_stability_map_curves_are_ordered_polylines(smap):
    hopf = [b for b in smap.boundaries if b.type == "hopf"]
    assert len(hopf) == 1  # the bulge is one curve from divergence line to divergence line
    b = hopf[0]
    steps = np.hypot(np.diff(b.x), np.diff(b.y)) / 0.05
    assert steps.max() < 1.5  # consecutive points are neighbours, never a jump across the map
    assert np.all(b.omega > 0)
    assert all(np.all(d.omega == 0) for d in smap.boundaries if d.type == "divergence")


def test_bad_input(model):
    with pytest.raises(InputError, match="no parameter"):
        linear.sweep(model, "K_phi", [0.1, 0.2])
    with pytest.raises(InputError, match="no parameter"):
        linear.modes(model, {"bogus": 1.0})
    with pytest.raises(InputError, match="no parameter"):
        linear.stability_map(model, "K_theta", [0.1], "K_nope", [0.1])
    with pytest.raises(InputError, match="no values"):
        linear.sweep(model, "K_theta", [])
    with pytest.raises(InputError, match="states"):
        linear.modes(model, state=[0.0, 0.0])
    with pytest.raises(InputError, match="not finite"):
        linear.sweep(model, "Omega", [0.0, 10.0])  # mu = V/(Omega R) is infinite at Omega = 0


def test_plots_draw(ktheta_sweep, smap, model):
    from flutter_casadi.plot import linear as pl

    fig = pl.plot_frequency_damping(ktheta_sweep)
    assert len(fig.axes[0].lines) == len(ktheta_sweep.mode_names)
    fig = pl.plot_root_locus(ktheta_sweep)
    assert len(fig.axes) == 2  # the locus and its colour bar
    pl.plot_damping(ktheta_sweep)
    fig = pl.plot_stability_map(smap)
    assert len(fig.axes[0].lines) == len(smap.boundaries)
    pl.plot_mode_shape(linear.modes(model), 0)
