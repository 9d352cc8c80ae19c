"""The collocation scheme of one mesh interval: nodes, Gauss points, Lagrange basis and its derivatives,
and a model's collocation residual on one interval.

In local coordinate ``z`` in ``[0, 1]`` the polynomial of degree ``m = NCOL`` interpolates the values
at the ``m + 1`` equally spaced nodes ``z_j = j / m``; the collocation equations hold at the ``m``
Gauss-Legendre points ``c_k`` (:func:`casadi.collocation_points`) with weights ``b_k``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, cached_property, lru_cache
from math import factorial

import casadi as ca
import numpy as np

from ...model.ode import Model


def interval_node_indices(ntst: int, ncol: int) -> np.ndarray:
    """Index array ``(N, m + 1)``: the profile nodes of each interval (neighbours share their ends)."""
    return np.arange(ntst)[:, None] * ncol + np.arange(ncol + 1)[None, :]


@cache
def scheme_of(ncol: int) -> CollocationScheme:
    """The :class:`CollocationScheme` of ``ncol`` points, one per process (its constants computed once)."""
    return CollocationScheme(ncol)


def _lagrange_polynomials(nodes: np.ndarray) -> list[np.polynomial.Polynomial]:
    """The Lagrange basis ``l_j`` on ``nodes`` as numpy polynomials (``l_j(nodes[k]) = delta_jk``)."""
    P = np.polynomial.Polynomial
    basis = []
    for j, zj in enumerate(nodes):
        others = np.delete(nodes, j)
        basis.append(P.fromroots(others) / np.prod(zj - others))
    return basis


@dataclass(frozen=True)
class CollocationScheme:
    """The interval-local constants of NCOL-point Gauss-Legendre collocation.

    Attributes:
        ncol: collocation points per interval (polynomial degree).
        nodes: the ``ncol + 1`` equally spaced interpolation nodes ``z_j`` in ``[0, 1]``.
        gauss: the Gauss-Legendre points ``c_k``; ``weights``: their quadrature weights ``b_k``.
        values: ``L[k, j] = l_j(c_k)``; ``derivatives``: ``D[k, j] = l_j'(c_k)``.
        top_derivative: ``d^m l_j / dz^m`` (constants): the ``m``-th derivative of the interval polynomial.
    """

    ncol: int

    @cached_property
    def nodes(self) -> np.ndarray:
        return np.linspace(0.0, 1.0, self.ncol + 1)

    @cached_property
    def gauss(self) -> np.ndarray:
        return np.array(ca.collocation_points(self.ncol, "legendre"))

    @cached_property
    def basis(self) -> list[np.polynomial.Polynomial]:
        return _lagrange_polynomials(self.nodes)

    @cached_property
    def weights(self) -> np.ndarray:
        return np.array([q.integ()(1.0) - q.integ()(0.0) for q in _lagrange_polynomials(self.gauss)])

    @cached_property
    def values(self) -> np.ndarray:
        return self.evaluate_basis(self.gauss)

    @cached_property
    def derivatives(self) -> np.ndarray:
        return np.array([[lj.deriv()(c) for lj in self.basis] for c in self.gauss])

    @cached_property
    def top_derivative(self) -> np.ndarray:
        return np.array([lj.deriv(self.ncol)(0.0) for lj in self.basis])

    @cached_property
    def power_coefficients(self) -> np.ndarray:
        """``C[j, k]``: the coefficient of ``z^k`` in ``l_j`` (``(m + 1, m + 1)``)."""
        return np.array([lj.coef for lj in self.basis])

    @cached_property
    def error_constant(self) -> float:
        """``C_m = max_z |prod_j (z - z_j)| / (m + 1)!`` over ``[0, 1]`` (sampled at 201 points): the
        interpolation error of the interval polynomial is ``C_m h^(m+1) |y^(m+1)|``."""
        z = np.linspace(0.0, 1.0, 201)
        omega = np.max(np.abs(np.prod(z[:, None] - self.nodes[None, :], axis=1)))
        return omega / factorial(self.ncol + 1)

    def evaluate_basis(self, z: np.ndarray) -> np.ndarray:
        """``B[q, j] = l_j(z_q)`` for local coordinates ``z``."""
        z = np.asarray(z, dtype=float)
        return np.stack([lj(z) for lj in self.basis], axis=-1)


@lru_cache(maxsize=16)
def interval_function(model: Model, ncol: int) -> ca.Function:
    """``(Y_i, T, h_i, p) -> Y_i D^T - h_i T f(Y_i B^T, p)``: the collocation residuals of one interval
    at its ``m = ncol`` Gauss points (``h_i`` times ``y' - T f``), ``n x m``, ``Y_i`` its ``n x (m + 1)``
    node values and ``B``, ``D`` the scheme's basis values and derivatives (in the interval's own
    variable) there; one per model and ``NCOL``, whatever the mesh, so that the kernels built from it
    are too."""
    scheme = scheme_of(ncol)
    n, m = model.n_states, ncol
    Y, T, h = ca.SX.sym("Y", n, m + 1), ca.SX.sym("T"), ca.SX.sym("h")
    p = ca.SX.sym("p", len(model.params))
    at_gauss = ca.mtimes(Y, ca.DM(scheme.values.T))  # n x m
    slopes = ca.mtimes(Y, ca.DM(scheme.derivatives.T))
    f = model.function.map(m)(at_gauss, p)
    return ca.Function("collocation_interval", [Y, T, h, p], [slopes - h * T * f])
