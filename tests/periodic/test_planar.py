"""Planar systems: Floquet multipliers by Liouville's formula, folds of cycles on a canard explosion.

FitzHugh-Nagumo, ``v' = v - v^3/3 - w + I``, ``w' = eps (v + a - b w)`` with ``a = 0.7``, ``b = 0.8``,
``eps = 0.08``: Hopf points at ``I = 0.331282`` and ``1.418718`` (closed form, below), subcritical,
so the small cycles are unstable and the relaxation oscillations stable; each canard explosion
between them has a fold of cycles, where the stability changes. Across the canard the cycle follows
the repelling slow manifold and the monodromy matrix amplifies the discretisation's error by about
``e^T``: the transfer matrices' product no longer gives the multipliers, Liouville's
``exp(int tr f_y dt)`` does.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flutter_casadi import Model
from flutter_casadi.equilibria.diagram import equilibrium_branches
from flutter_casadi.periodic import periodic_branches

A, B, EPS = 0.7, 0.8, 0.08


def fitzhugh_nagumo() -> Model:
    def rhs(y, p):
        v, w = y[0], y[1]
        return [v - v**3 / 3 - w + p["I"], p["eps"] * (v + p["a"] - p["b"] * w)]

    return Model(name="fhn", states=["v", "w"], params={"I": 0.0, "a": A, "b": B, "eps": EPS}, rhs=rhs)


def hopf_currents() -> list[float]:
    """Trace zero, ``1 - v^2 - eps b = 0``, at the equilibrium ``v``; then ``I = v^3/3 - v + w``."""
    out = []
    for v in (-np.sqrt(1 - EPS * B), np.sqrt(1 - EPS * B)):
        w = (v + A) / B
        out.append(v**3 / 3 - v + w)
    return sorted(out)


@pytest.fixture(scope="module")
def family():
    model = fitzhugh_nagumo()
    eq = equilibrium_branches(model, "I", 0.0, 2.0)
    (cycles,) = periodic_branches(model, eq, "I", 0.0, 2.0)
    return model, eq, cycles


def test_hopf_points_and_the_family_between_them(family):
    _, eq, cycles = family
    hopf = sorted(s.params["I"] for b in eq for s in b.special_of("HB"))
    assert np.allclose(hopf, hopf_currents(), atol=1e-7)
    assert "shrank onto the equilibrium" in cycles.stop_reason


def test_each_canard_explosion_has_a_fold_where_the_stability_changes(family):
    _, _, cycles = family
    folds = cycles.special_of("LPC")
    assert len(folds) == 2
    assert 0.3241 < folds[0].params["I"] < 0.3242 and 1.4258 < folds[1].params["I"] < 1.4259
    stable = np.array([p.stable for p in cycles.points])
    i, j = folds[0].index, folds[1].index
    assert not stable[1 : i - 1].any() and stable[i + 1 : j - 1].all() and not stable[j + 1 :].any()
    for p in cycles.points:  # planar: the trivial multiplier is 1, the other real and positive
        assert p.spectrum.size == 2 and np.all(p.spectrum.imag == 0) and np.all(p.spectrum.real > 0)


def test_the_multiplier_of_a_small_cycle_against_the_variational_equation(family):
    model, _, cycles = family
    point = cycles.points[5]
    T, current = point.values["period"], point.values["I"]
    p = model.parameter_vector({"I": current})
    y0 = np.array(point.u[:2])  # the orbit at t = 0

    def variational(t, z):
        y, M = z[:2], z[2:].reshape(2, 2)
        J = np.asarray(model.jacobian(y, p)[0])
        return np.concatenate([model(y, p), (J @ M).ravel()])

    start = np.concatenate([y0, np.eye(2).ravel()])
    z = solve_ivp(variational, (0, T), start, rtol=1e-12, atol=1e-14).y[:, -1]
    exact = sorted(np.abs(np.linalg.eigvals(z[2:].reshape(2, 2))))
    assert np.allclose(sorted(np.abs(point.spectrum)), exact, rtol=1e-6)
    assert exact[1] > 1.05  # an unstable cycle: the Hopf point is subcritical
