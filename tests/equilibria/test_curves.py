"""Two-parameter curves of Hopf and fold points, and their codimension-two points, against closed forms."""

import numpy as np
import pytest

from flutter_casadi import CurvePlane, Model
from flutter_casadi.equilibria.curves import bifurcation_curve
from flutter_casadi.equilibria.diagram import equilibrium_branches
from flutter_casadi.equilibria.normal_forms import fold_coefficient, lyapunov_coefficient
from flutter_casadi.equilibria.problem import EquilibriumProblem
from flutter_casadi.model.library import load_model


def cusp():
    """x' = a + b x - x^3, y' = -y: folds on 27 a^2 = 4 b^3, cusp at a = b = 0."""
    return Model(
        "cusp", ["x", "y"], {"a": 0.0, "b": 1.0}, lambda y, p: [p["a"] + p["b"] * y[0] - y[0] ** 3, -y[1]]
    )


def bogdanov_takens():
    """x' = y, y' = b1 + b2 x + x^2 - x y: Hopf curve b1 = 0 (b2 < 0), folds on b2^2 = 4 b1, BT at 0."""
    return Model(
        "bt",
        ["x", "y"],
        {"b1": 0.0, "b2": -1.0},
        lambda y, p: [y[1], p["b1"] + p["b2"] * y[0] + y[0] ** 2 - y[0] * y[1]],
    )


def bautin(omega=1.0):
    """Generalised-Hopf normal form r' = r (mu + beta r^2 - r^4): Hopf at mu = 0, l1 = 2 beta / omega."""

    def rhs(y, p):
        r2 = y[0] ** 2 + y[1] ** 2
        g = p["beta"] * r2 - r2**2
        return [p["mu"] * y[0] - omega * y[1] + y[0] * g, omega * y[0] + p["mu"] * y[1] + y[1] * g]

    return Model("bautin", ["x", "y"], {"mu": -0.5, "beta": -1.0}, rhs)


def test_fold_curve_and_cusp():
    m = cusp()
    (lp, *_) = [
        s for b in equilibrium_branches(m, "a", -2, 2, {"b": 1.0}, start=[1.0, 0]) for s in b.special_of("LP")
    ]
    curve = bifurcation_curve(m, lp, CurvePlane(["a", "b"], [(-2, 2), (-0.5, 1.5)]))
    a, b = curve.column("a"), curve.column("b")
    assert np.allclose(27 * a**2, 4 * b**3, atol=1e-9)
    assert a.min() < -0.4 and a.max() > 0.4  # both fold branches, through the cusp
    (cp,) = curve.special_of("CP")
    assert abs(cp.params["a"]) < 1e-8 and abs(cp.params["b"]) < 1e-6


def test_hopf_curve_through_bogdanov_takens():
    m = bogdanov_takens()
    (hb,) = equilibrium_branches(m, "b1", -0.5, 0.5, {"b2": -1.0, "b1": -0.3}, start=[0.3, 0])[0].special_of(
        "HB"
    )
    assert abs(hb.params["b1"]) < 1e-10 and hb.data["omega"] == pytest.approx(1.0, abs=1e-10)
    curve = bifurcation_curve(m, hb, CurvePlane(["b1", "b2"], [(-1, 1), (-1, 1)]))
    assert np.allclose(curve.column("b1"), 0, atol=1e-9)  # the Hopf (and neutral-saddle) curve b1 = 0
    kappa, b2 = curve.column("kappa"), curve.column("b2")
    assert np.allclose(kappa, -b2, atol=1e-9)  # omega^2 = det A = -b2
    (bt,) = curve.special_of("BT")
    assert abs(bt.params["b2"]) < 1e-8 and abs(bt.params["b1"]) < 1e-9


@pytest.mark.parametrize("beta", [-1.0, 0.5])
@pytest.mark.parametrize("omega", [1.0, 2.5])
def test_first_lyapunov_coefficient_closed_form(beta, omega):
    m = bautin(omega)
    problem = EquilibriumProblem(m, "mu", {"beta": beta})
    l1, w = lyapunov_coefficient(problem.natural_field, np.zeros(2), [0.0])
    assert w == pytest.approx(omega, abs=1e-12)
    assert l1 == pytest.approx(2 * beta / omega, rel=1e-12)  # unit critical eigenvector: r^2 = 2 abs(z)^2


def test_generalised_hopf_on_the_hopf_curve():
    m = bautin()
    (hb,) = equilibrium_branches(m, "mu", -1, 1, {"beta": -1.0})[0].special_of("HB")
    assert hb.data["first_lyapunov"] == pytest.approx(-2.0, rel=1e-10)
    curve = bifurcation_curve(m, hb, CurvePlane(["mu", "beta"], [(-1, 1), (-2, 2)]))
    (gh,) = curve.special_of("GH")
    assert abs(gh.params["beta"]) < 1e-9 and abs(gh.params["mu"]) < 1e-10


def test_fold_coefficient_of_the_fold_normal_form():
    m = Model("fold", ["x"], {"mu": 0.0}, lambda y, p: [p["mu"] - 3 * y[0] ** 2])
    problem = EquilibriumProblem(m, "mu", {})
    assert fold_coefficient(problem.natural_field, np.zeros(1), [0.0]) == pytest.approx(-3.0, rel=1e-12)


def test_basic_hopf_bulge_is_symmetric():
    """The basic model's Hopf curve in (K_theta, K_psi) is symmetric about K_theta = K_psi (paper fig 7a)."""
    m = load_model("basic")
    hb = equilibrium_branches(m, "K_theta", 0, 0.5, {"K_psi": 0.3})[0].special_of("HB")[0]
    curve = bifurcation_curve(m, hb, CurvePlane(["K_theta", "K_psi"], [(0, 1), (0, 1)]))
    kt, kp = curve.column("K_theta"), curve.column("K_psi")
    bt = curve.special_of("BT")
    assert len(bt) == 2
    (a, b) = bt
    assert a.params["K_theta"] == pytest.approx(b.params["K_psi"], abs=1e-10)
    assert a.params["K_psi"] == pytest.approx(b.params["K_theta"], abs=1e-10)
    for point in bt:  # a double zero eigenvalue: the last two characteristic coefficients vanish
        J = np.array(m.jacobian(np.zeros(4), m.parameter_vector(point.params))[0])
        coefficients = np.poly(J)
        assert abs(coefficients[-1]) < 1e-9 * abs(coefficients[-3]) and abs(coefficients[-2]) < 1e-9 * abs(
            coefficients[-3]
        )
    # the curve is its own mirror image about K_theta = K_psi: mirrored points are Hopf points
    hopf = curve.column("kappa") > 1
    for x, y, w in zip(kt[hopf], kp[hopf], curve.column("omega")[hopf], strict=True):
        J = np.array(m.jacobian(np.zeros(4), m.parameter_vector({"K_theta": y, "K_psi": x}))[0])
        mu = np.linalg.eigvals(J)
        k = np.argmin(np.abs(mu - 1j * w))
        assert abs(mu[k].real) < 1e-8 and abs(mu[k].imag - w) < 1e-8


def test_freeplay_hopf_points_insensitive_to_sharpness_below_1e_4():
    """Paper fig 10: HB1 and HB2 do not move perceptibly for e/d below 1e-4."""
    m = load_model("basic-freeplay")
    branches = equilibrium_branches(
        m, "K_theta", 0, 0.5, {"K_psi": 0.3}, start=[0.002, 0.0004, 0, 0], state_bound=0.5, mirror=False
    )
    for hb in branches[0].special_of("HB"):
        plane = CurvePlane(["K_theta", "eps_ratio"], [(0, 1), (1e-6, 1e-2)], scales=["linear", "log"])
        curve = bifurcation_curve(m, hb, plane)
        e, k = curve.column("eps_ratio"), curve.column("K_theta")
        assert e.min() == pytest.approx(1e-6) and e.max() == pytest.approx(1e-2)
        low = e <= 1e-4
        assert np.ptp(k[low]) < 1e-9
        assert k[np.argmax(e)] > k[low].max()  # the Hopf point moves up as the edges soften
