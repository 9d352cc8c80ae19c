"""Equilibria ``f(y, p) = 0`` of a model under one free parameter as a continuation problem: its
stability and the location of its special points.

Unknowns ``u = [y, lambda]``, residual ``G(u) = f(y, p(lambda))``. Stability from the eigenvalues
of ``f_y``. Test functions between accepted points:

    LP: the parameter component of the tangent, ``t_lambda`` (a fold turns the branch);
    BP: ``sign det [G_u; t^T]`` (changes only where branches cross);
    HB: ``prod_{i<j} (mu_i + mu_j)`` over the eigenvalues ``mu`` of ``f_y`` (vanishes when a complex
        pair crosses the imaginary axis; neutral saddles are rejected on location),
        scaled to its geometric mean so that it stays finite.

Each sign change is located by Newton on the point's defining system
(:mod:`flutter_casadi.equilibria.defining_systems`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cache

import casadi as ca
import numpy as np

from ..core.branch import Point, SpecialPoint
from ..core.evaluation import Evaluator
from ..core.newton import jacobian_function, newton
from ..core.problem import ContinuationProblem, Event
from ..core.scales import natural_expression, to_natural
from ..errors import ConvergenceError, InputError
from ..model.ode import Model
from .defining_systems import branch_point_system, fold_system, hopf_guess, hopf_system, null_vector
from .normal_forms import lyapunov_coefficient

CRITICAL = 1e-7  # |Re mu| below this (relative) counts as on the imaginary axis


class EquilibriumProblem(ContinuationProblem):
    """Equilibria of ``model`` with parameter ``param`` free and the others at ``params``."""

    kind = "equilibrium"
    test_names = ("LP", "BP", "HB")
    uses_determinant = True

    def __init__(self, model: Model, param: str, params: Mapping[str, float], scale: str = "linear"):
        model.check_param(param)
        self.model = model
        self.scale = scale
        self.params = model.parameter_dict(model.parameter_vector(params))
        self.state_names = list(model.states)
        self.parameters = [param]
        n = model.n_states
        self.parameter_index = n
        y, q = ca.SX.sym("y", n), ca.SX.sym("q", 1)
        fyq = model.function(
            y, model.parameter_expression(self.params, [param], natural_expression(q, scale))
        )
        self.vector_field = ca.Function("f", [y, q], [fyq])  # f(y, q): the free parameter as q
        p = ca.SX.sym("p", 1)
        natural = model.function(y, model.parameter_expression(self.params, [param], p))
        self.natural_field = ca.Function("f", [y, p], [natural])  # f(y, p) in the natural parameter
        u = ca.vertcat(y, q)
        self.residual = ca.Function("G", [u, ca.SX.sym("data", 0)], [fyq])
        self.state_jacobian = ca.Function("f_y", [u], [ca.jacobian(fyq, y)])
        self._state_jacobian = Evaluator(self.state_jacobian, dense=True)
        self._finish()

    def f_y(self, u: np.ndarray) -> np.ndarray:
        """The state Jacobian ``f_y`` at ``u`` (a dense array)."""
        return self._state_jacobian(u)[0]

    def unknown_name(self, index: int) -> str:
        return [*self.state_names, *self.parameters][index]

    # --- output ----------------------------------------------------------------------------
    def point(self, u: np.ndarray) -> Point:
        n = self.model.n_states
        eig = np.linalg.eigvals(self.f_y(u))
        values = {
            self.parameters[0]: self.natural(u),
            **dict(zip(self.state_names, map(float, u[:n]), strict=True)),
        }
        return Point(u=np.array(u, float), values=values, stable=bool(np.all(eig.real < 0)), spectrum=eig)

    def report_value(self, index: int, value: float) -> float:
        return to_natural(value, self.scale) if index == self.parameter_index else value

    def natural(self, u: np.ndarray) -> float:
        """The continued parameter's value at ``u`` (undoing its scale)."""
        return to_natural(u[self.parameter_index], self.scale)

    def full_params(self, u: np.ndarray) -> dict[str, float]:
        return {**self.params, self.parameters[0]: self.natural(u)}

    def special_point(self, event: Event, index: int) -> SpecialPoint:
        u = event.u
        eig = np.linalg.eigvals(self.f_y(u))
        off_axis = np.abs(eig.real) > CRITICAL * (1 + np.abs(eig))
        data = {"eigenvalues": eig, "stable": bool(np.all(eig.real[off_axis] < 0)), **event.data}
        return SpecialPoint(
            event.type, index, self.full_params(u), u[: self.model.n_states].copy(), data, u.copy()
        )

    # --- tests and location ----------------------------------------------------------------
    def test_functions(self, point: Point, tangent: np.ndarray) -> dict[str, float]:
        return {
            "LP": float(tangent[self.parameter_index]),
            "BP": float(point.info["augmented_det_sign"]),
            "HB": hopf_test(point.spectrum),
        }

    def locate(self, name: str, before: Point, after: Point, tangent: np.ndarray, guess: np.ndarray):
        n = self.model.n_states
        J = self.f_y(guess)
        try:
            if name == "LP":
                v = null_vector(J)
                z = _solve(fold_system(self.vector_field, v), np.concatenate([guess, v]), "fold (LP)")
                return Event("LP", z[: n + 1], True)
            if name == "BP":
                Gu = self.G_u(guess).toarray()
                psi = null_vector(Gu.T)
                z = _solve(branch_point_system(self.vector_field), np.concatenate([guess, psi, [0.0]]), "BP")
                return Event("BP", z[: n + 1], True)
            if name == "HB":
                pair = hopf_guess(J)
                if pair is None:
                    return None
                lam, v = pair
                z0 = np.concatenate([guess, v.real, v.imag, [lam.imag]])
                z = _solve(hopf_system(self.vector_field, v.real, v.imag), z0, "Hopf (HB)")
                omega = float(z[-1])
                if abs(omega) < CRITICAL:
                    return None  # a neutral saddle, not a Hopf point
                a, b = z[n + 1 : 2 * n + 1], z[2 * n + 1 : 3 * n + 1]
                vec = a + 1j * b
                l1, _ = lyapunov_coefficient(self.natural_field, z[:n], [self.natural(z)])
                data = {"omega": abs(omega), "eigenvector": vec, "first_lyapunov": l1}
                return Event("HB", z[: n + 1], True, data)
        except ConvergenceError as exc:
            return Event(name, guess, False, {"note": str(exc)})
        raise ValueError(f"no test function {name!r}")


def hopf_test(eigenvalues: np.ndarray) -> float:
    """``prod_{i<j} (mu_i + mu_j)`` as ``sign * |.|^(1/npairs)``: real, continuous, zero at a Hopf point."""
    mu = np.asarray(eigenvalues)
    i, j = _pairs(mu.size)
    sums = mu[i] + mu[j]
    if sums.size == 0:
        return 1.0
    mags = np.abs(sums)
    if np.any(mags == 0):
        return 0.0
    sign = np.real(np.prod(sums / mags))
    return float(np.sign(sign) * np.exp(np.mean(np.log(mags))))


@cache
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(n, 1)``, once per size."""
    return np.triu_indices(n, 1)


def _solve(system: ca.Function, z0: np.ndarray, what: str) -> np.ndarray:
    return newton(jacobian_function(system), z0, residual_tol=1e-11, step_tol=1e-13, max_iter=30, what=what).x


def find_equilibrium(model: Model, params: Mapping[str, float], guess: Sequence[float]) -> np.ndarray:
    """The equilibrium ``f(y, p) = 0`` nearest ``guess`` by Newton; :class:`ConvergenceError` if none."""
    guess = np.asarray(guess, float)
    if guess.shape != (model.n_states,):
        raise InputError(f"start has {guess.size} values; model {model.name!r} has {model.n_states} states")
    y = ca.SX.sym("y", model.n_states)
    F = ca.Function("f", [y], [model.function(y, model.parameter_vector(params))])
    start = ",".join(f"{v:g}" for v in guess)
    try:
        return newton(jacobian_function(F), guess, residual_tol=1e-12, step_tol=1e-14, max_iter=50).x
    except ConvergenceError as exc:
        raise ConvergenceError(f"no equilibrium found from the start {start}: {exc}") from None
