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
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

from .errors import ConvergenceError

# Minimum degree on A^T + A with partial pivoting: on the bordered collocation Jacobians (banded
# blocks, dense rows and columns) a third of COLAMD's fill, and a tenth on the extended systems of
# cycle bifurcations, at the same backward error (natural order fills the extended systems densely)
LU_DEFAULTS: Mapping[str, Any] = {"permc_spec": "MMD_AT_PLUS_A"}


def to_csc(m: ca.DM) -> sp.csc_matrix:
    """A CasADi DM (sparse) as a scipy CSC matrix, structural zeros kept out."""
    m = ca.DM(m)
    colind, row = m.sparsity().get_ccs()
    return sp.csc_matrix((np.asarray(m.nonzeros()).ravel(), row, colind), shape=m.shape)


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
    singular, the iterate is not finite, or ``max_iter`` iterations do not converge.
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a diverging iterate: raised below
        return _iterate(F_and_J, x0, residual_tol, step_tol, max_iter, what, residual, lu_options)


def _iterate(F_and_J, x0, residual_tol, step_tol, max_iter, what, residual, lu_options) -> NewtonResult:
    x = np.array(x0, dtype=float)
    res = step = np.inf
    converging = False
    J = None
    for it in range(1, max_iter + 1):
        if converging and residual is not None:
            f = np.asarray(residual(x)).ravel()
        else:
            f, J = F_and_J(x)
            f = np.asarray(f).ravel()
            J = J if sp.issparse(J) else to_csc(J)
        res = float(np.max(np.abs(f))) if f.size else 0.0
        if not np.isfinite(res):
            raise ConvergenceError(f"{what}: residual is not finite")
        if converging and res <= residual_tol * (1 + float(np.max(abs(J) @ np.abs(x), initial=0.0))):
            return NewtonResult(x, it - 1, res, step)
        if converging and residual is not None:  # not converged after all: a fresh Jacobian
            f, J = F_and_J(x)
            f = np.asarray(f).ravel()
            J = J if sp.issparse(J) else to_csc(J)
        try:
            dx = factorize(J, **(lu_options or {}))(-f)
        except (RuntimeError, ValueError) as exc:
            raise ConvergenceError(f"{what}: singular Jacobian ({exc})") from None
        x = x + dx
        step = float(np.max(np.abs(dx))) if dx.size else 0.0
        if not np.isfinite(step):
            raise ConvergenceError(f"{what}: step is not finite")
        converging = step <= step_tol * (1 + np.max(np.abs(x)))
    raise ConvergenceError(f"{what}: no convergence in {max_iter} iterations (residual {res:.2e})")


def unit(size: int, index: int) -> np.ndarray:
    """The ``index``-th unit vector of length ``size`` (``index`` may count from the end)."""
    e = np.zeros(size)
    e[index] = 1.0
    return e


def with_row(A: sp.spmatrix, row: np.ndarray) -> sp.csc_matrix:
    """``[A; row^T]`` in CSC, ``row`` dense (every entry kept): one pass over ``A``'s entries."""
    A = A.tocsc() if sp.issparse(A) else sp.csc_matrix(A)
    m, n = A.shape
    ends = A.indptr[1:]
    data = np.insert(A.data, ends, np.asarray(row, dtype=float).ravel())
    indices = np.insert(A.indices, ends, m)
    return sp.csc_matrix((data, indices, A.indptr + np.arange(n + 1)), shape=(m + 1, n))


def factorize(A: sp.spmatrix, with_sign: bool = False, **lu_options: Any):
    """``b -> A^-1 b`` from one LU factorisation (sparse SuperLU; small systems dense, solved per call);
    with ``with_sign``, the pair ``(solve, sign det A)``.

    ``lu_options`` are ``scipy.sparse.linalg.splu``'s (``permc_spec``, ``diag_pivot_thresh``) over
    :data:`LU_DEFAULTS`. Raises ``ValueError`` (or SuperLU's ``RuntimeError``) on a singular or
    non-finite ``A``; the returned solve raises ``ValueError`` on a non-finite solution.
    """
    if A.shape[0] <= 60:
        Ad = A.toarray() if sp.issparse(A) else np.asarray(A, dtype=float)
        if not np.all(np.isfinite(Ad)):
            raise ValueError("non-finite Jacobian")
        solve = _checked(lambda b: _dense_solve(Ad, b))
        return (solve, float(np.linalg.slogdet(Ad)[0])) if with_sign else solve
    lu = sparse_lu(A, **lu_options)
    return (_checked(lu.solve), _lu_sign(lu)) if with_sign else _checked(lu.solve)


def sparse_lu(A: sp.spmatrix, **lu_options: Any) -> spla.SuperLU:
    """SuperLU's factorisation of ``A`` with ``lu_options`` over :data:`LU_DEFAULTS`."""
    return spla.splu(sp.csc_matrix(A), **{**LU_DEFAULTS, **lu_options})


def _dense_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        raise ValueError("singular matrix") from None


def _checked(solve: Callable[[np.ndarray], np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    def checked(b: np.ndarray) -> np.ndarray:
        x = solve(b)
        if not np.all(np.isfinite(x)):
            raise ValueError("singular matrix")
        return x

    return checked


def solve_sparse(A: sp.spmatrix, b: np.ndarray, **lu_options: Any) -> np.ndarray:
    """``A^-1 b`` by sparse LU (dense for small systems); raises on singular ``A``."""
    return factorize(A, **lu_options)(b)


def determinant_sign(A: sp.spmatrix, **lu_options: Any) -> float:
    """``sign(det A)`` from an LU factorisation (0 when singular)."""
    if A.shape[0] <= 60:
        sign, _ = np.linalg.slogdet(A.toarray())
        return float(sign)
    try:
        return _lu_sign(sparse_lu(A, **lu_options))
    except RuntimeError:
        return 0.0


def _lu_sign(lu: spla.SuperLU) -> float:
    """``sign det A`` from ``P_r A P_c = L U`` (``L`` unit lower triangular)."""
    return float(np.prod(np.sign(lu.U.diagonal())) * _parity(lu.perm_r) * _parity(lu.perm_c))


def _parity(perm: np.ndarray) -> int:
    """Sign of a permutation, ``(-1)^(n - cycles)``: its cycles are the components of its graph."""
    n = len(perm)
    graph = sp.csr_matrix((np.ones(n), (np.arange(n), np.asarray(perm))), shape=(n, n))
    cycles, _ = connected_components(graph, directed=True, connection="weak")
    return -1 if (n - cycles) % 2 else 1
