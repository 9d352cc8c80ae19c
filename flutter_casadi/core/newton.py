"""Newton's method on square sparse systems ``F(x) = 0`` given as CasADi Functions.

The one Newton iteration of the project: the continuation corrector, the start of a branch and every
defining system of a special point are solved here. The Jacobian is CasADi's exact sparse one,
factorised by SuperLU (scipy). Convergence means ``|dx|_inf <= step_tol (1 + |x|_inf)`` and
``|F|_inf <= residual_tol (1 + max_i sum_j |J_ij x_j|)``: the residual is measured against the size
of the terms that make it up, so that badly scaled systems (a Hopf system with ``f_y^2``, a model in
SI units) converge to the accuracy their floating-point evaluation allows.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..errors import ConvergenceError, SingularSolutionError
from .evaluation import Evaluator
from .sparse import DENSE_LIMIT, factorize, to_csc

SINGULAR_ITERATIONS = 2  # iterations at a converged residual whose step does not shrink: singular


def jacobian_function(F: ca.Function) -> ca.Function:
    """``x -> (F(x), dF/dx(x))`` with the exact sparse Jacobian."""
    x = ca.SX.sym("x", F.size1_in(0)) if F.is_a("SXFunction") else ca.MX.sym("x", F.size1_in(0))
    f = F(x)
    return ca.Function(f"{F.name()}_with_jacobian", [x], [f, ca.jacobian(f, x)])


@dataclass
class NewtonResult:
    """The root ``x``, the iterations taken and the final residual and step norms."""

    x: np.ndarray
    iterations: int
    residual: float
    step: float


def newton(
    F_and_J: ca.Function | Callable[[np.ndarray], tuple[np.ndarray, sp.spmatrix]],
    x0: np.ndarray,
    residual_tol: float = 1e-10,
    step_tol: float = 1e-10,
    max_iter: int = 12,
    what: str = "Newton",
    residual: Callable[[np.ndarray], np.ndarray] | None = None,
    lu_options: Mapping[str, Any] | None = None,
) -> NewtonResult:
    """Solve ``F(x) = 0`` from ``x0``; ``F_and_J(x) -> (F, dF/dx)`` (e.g. ``jacobian_function(F)``).

    ``residual(x) -> F`` alone, when given, saves the Jacobian where only the residual is needed:
    after a converged step, the last Jacobian measures the residual's terms (they differ by the step).
    ``lu_options`` go to SuperLU (:func:`factorize`).
    Raises :class:`ConvergenceError` (saying ``what`` failed and why) when the Jacobian is
    singular, the iterate is not finite, or ``max_iter`` iterations do not converge; its subclass
    :class:`SingularSolutionError` early, when the residual has converged for more than
    :data:`SINGULAR_ITERATIONS` iterations while the step has not shrunk (by half from one to the
    next: the Jacobian is numerically singular at the solution, the steps are rounding amplified,
    and no further iteration converges).
    """
    if isinstance(F_and_J, ca.Function):  # numpy in and out, no DM conversions (dense when small)
        F_and_J = Evaluator(F_and_J, dense=F_and_J.size1_in(0) <= DENSE_LIMIT)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a diverging iterate: raised below
        return _iterate(F_and_J, x0, residual_tol, step_tol, max_iter, what, residual, lu_options)


def _matrix(J) -> sp.spmatrix | np.ndarray:
    """A Jacobian as the solvers take it: scipy sparse or a dense array as given, a DM as CSC."""
    return J if sp.issparse(J) or isinstance(J, np.ndarray) else to_csc(J)


def _iterate(F_and_J, x0, residual_tol, step_tol, max_iter, what, residual, lu_options) -> NewtonResult:
    x = np.array(x0, dtype=float)
    res = step = np.inf
    converging = False
    J = None
    at_rounding = 0  # consecutive iterations with the residual converged and the step not shrinking
    previous_step = np.inf
    for it in range(1, max_iter + 1):
        if converging and residual is not None:
            f = np.asarray(residual(x)).ravel()
        else:
            f, J = F_and_J(x)
            f = np.asarray(f).ravel()
            J = _matrix(J)
        res = float(np.max(np.abs(f))) if f.size else 0.0
        if not np.isfinite(res):
            raise ConvergenceError(f"{what}: residual is not finite")
        stalled = step > 0.5 * previous_step
        small = (
            (converging or stalled)
            and J is not None
            and res <= residual_tol * (1 + float(np.max(abs(J) @ np.abs(x), initial=0.0)))
        )
        if converging and small:
            return NewtonResult(x, it - 1, res, step)
        at_rounding = at_rounding + 1 if small and stalled else 0
        if at_rounding > SINGULAR_ITERATIONS:
            raise SingularSolutionError(
                f"{what}: singular at its solution (residual {res:.2e}, the step {step:.2e} not "
                f"shrinking for {at_rounding} iterations)"
            )
        if converging and residual is not None:  # not converged after all: a fresh Jacobian
            f, J = F_and_J(x)
            f = np.asarray(f).ravel()
            J = _matrix(J)
        try:
            dx = factorize(J, **(lu_options or {}))(-f)
        except (RuntimeError, ValueError) as exc:
            raise ConvergenceError(f"{what}: singular Jacobian ({exc})") from None
        x = x + dx
        previous_step, step = step, float(np.max(np.abs(dx))) if dx.size else 0.0
        if not np.isfinite(step):
            raise ConvergenceError(f"{what}: step is not finite")
        converging = step <= step_tol * (1 + np.max(np.abs(x)))
    raise ConvergenceError(f"{what}: no convergence in {max_iter} iterations (residual {res:.2e})")
