"""The collocation mesh, its error estimate and its adaptation to a tolerance (equidistribution).

In interval ``i`` the collocation polynomial has the constant ``m``-th derivative (``m = NCOL``)

    d_i = (1 / h_i^m) sum_j (d^m l_j / dz^m) y_{i,j},

and the ``(m + 1)``-th derivative is estimated by the centred difference of the neighbours
(periodically wrapped, since the orbit is closed)

    D_{i,s} = |d_{i+1,s} - d_{i-1,s}| / (h_{i-1} / 2 + h_i + h_{i+1} / 2).

The interpolation error of the polynomial between its nodes is then, relative to each state's range
``r_s`` over the orbit (:func:`interval_errors`),

    e_i = max_s C_m h_i^(m+1) D_{i,s} / r_s,      C_m = max_z |prod_j (z - z_j)| / (m + 1)!,

and the mesh is best when ``e_i`` is the same in every interval (AUTO's and COLSYS's
equidistribution): the density ``rho_i = e_i^(1/(m+1)) / h_i`` times ``h_i`` constant. A mesh of
``N`` intervals so placed has the error ``(sum_i e_i^(1/(m+1)) / N)^(m+1)``, so a tolerance ``tol``
needs ``N >= sum_i e_i^(1/(m+1)) / tol^(1/(m+1))`` intervals (:func:`required_intervals`).
:func:`adapt_mesh` places ``N`` (default: the same) intervals where the cumulative integral of
``rho`` (piecewise linear) crosses ``k E(1) / N`` and interpolates the profile onto the new nodes with
the old collocation polynomials. A floor on ``rho`` (a fraction of its mean) keeps intervals from
growing without bound where the orbit is locally nearly polynomial.

The estimate is of the orbit between mesh points; the period and the values at the mesh points are
superconvergent (``O(h^(2m))``), typically one to two orders more accurate.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...errors import InputError
from .scheme import CollocationScheme, interval_node_indices, scheme_of

DENSITY_FLOOR = 0.02  # rho never below this fraction of its mean
NTST_MIN, NTST_MAX = 20, 2000  # the range of mesh sizes chosen for a tolerance
MESH_TOL = 1e-6  # default estimated interpolation error of orbits (relative to each state's range)
REMESH_SHIFT = 1e-2  # the most a correction onto an adapted mesh may move T or a parameter (relative)


def shifted(before: np.ndarray, after: np.ndarray) -> bool:
    """Whether a correction onto an adapted mesh moved the scalars ``before`` (T, parameters) to
    ``after`` by more than :data:`REMESH_SHIFT` relative: a discretisation shifts them by far less,
    so Newton has left for another solution."""
    return bool(np.any(np.abs(after - before) > REMESH_SHIFT * (1 + np.abs(before))))


@dataclass(frozen=True, eq=False)
class Mesh:
    """Mesh points ``0 = tau_0 < ... < tau_N = 1`` and the collocation degree ``ncol``."""

    points: np.ndarray
    ncol: int = 4

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 1 or pts.size < 2 or pts[0] != 0.0 or pts[-1] != 1.0 or np.any(np.diff(pts) <= 0):
            raise InputError("a collocation mesh must increase strictly from 0 to 1")
        if self.ncol < 1:
            raise InputError("NCOL must be at least 1")
        object.__setattr__(self, "points", pts)

    @classmethod
    def uniform(cls, ntst: int, ncol: int = 4) -> Mesh:
        if ntst < 1:
            raise InputError("NTST must be at least 1")
        return cls(np.linspace(0.0, 1.0, ntst + 1), ncol)

    @property
    def ntst(self) -> int:
        return self.points.size - 1

    @cached_property
    def widths(self) -> np.ndarray:
        return _read_only(np.diff(self.points))

    @property
    def scheme(self) -> CollocationScheme:
        return scheme_of(self.ncol)

    @property
    def n_nodes(self) -> int:
        return self.ntst * self.ncol + 1

    @cached_property
    def nodes(self) -> np.ndarray:
        """The rescaled times ``tau`` of all profile nodes (``N m + 1`` of them, ``tau = 0`` to ``1``)."""
        inner = self.points[:-1, None] + self.widths[:, None] * self.scheme.nodes[None, :-1]
        return _read_only(np.append(inner.ravel(), 1.0))

    @cached_property
    def node_shares(self) -> np.ndarray:
        """Each node's share of ``tau`` (half the distance between its neighbours; the arclength weights)."""
        tau = self.nodes
        return _read_only(0.5 * (np.diff(tau, prepend=tau[0]) + np.diff(tau, append=tau[-1])))

    def interval_nodes(self) -> np.ndarray:
        """Index array ``(N, m + 1)``: profile node indices of each interval (ends shared)."""
        return self._interval_nodes

    @cached_property
    def _interval_nodes(self) -> np.ndarray:
        return _read_only(interval_node_indices(self.ntst, self.ncol))

    def evaluate(self, profile: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The piecewise collocation polynomial of ``profile`` (``(N m + 1, n)``) at times ``tau``."""
        tau = np.mod(np.asarray(tau, dtype=float), 1.0)
        i = np.clip(np.searchsorted(self.points, tau, side="right") - 1, 0, self.ntst - 1)
        z = (tau - self.points[i]) / self.widths[i]
        B = self.scheme.evaluate_basis(z)  # (q, m + 1)
        Y = profile[self.interval_nodes()[i]]  # (q, m + 1, n)
        return np.einsum("qj,qjs->qs", B, Y)

    def extrema(self, profile: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(max, min)`` per state of the piecewise polynomial (not only of its nodes).

        The extreme node of each state is refined by the critical points of the polynomials of
        the intervals sharing it (real roots in ``[0, 1]`` of the derivative, all at once as the
        eigenvalues of the companion matrices).
        """
        coef = self.scheme.power_coefficients  # (m + 1 basis, m + 1 powers)
        intervals, n = self.interval_nodes(), profile.shape[1]
        signs = np.repeat([1.0, -1.0], n)  # rows: (sign, state) pairs
        states = np.tile(np.arange(n), 2)
        best_node = np.argmax(signs[None, :] * profile[:, states], axis=0)
        best = signs * profile[best_node, states]
        # the interval before and the one after the extreme node, both at once: rows (side, sign, state)
        i = np.clip((best_node[None, :] + np.array([[-1], [0]])) // self.ncol, 0, self.ntst - 1).ravel()
        rows = np.tile(states, 2)
        power = np.einsum("jk,rj->rk", coef, profile[intervals[i], rows[:, None]])  # (rows, m + 1)
        z = _unit_interval_roots(power[:, 1:] * np.arange(1, self.ncol + 1))
        values = np.zeros_like(z)
        for k in range(self.ncol, -1, -1):  # Horner
            values = values * np.nan_to_num(z) + power[:, k, None]
        values = np.where(np.isnan(z), -np.inf, np.tile(signs, 2)[:, None] * values)
        best = np.maximum(best, np.max(values, axis=1, initial=-np.inf).reshape(2, -1).max(axis=0))
        best = signs * best
        return best[:n], best[n:]


def _unit_interval_roots(coefficients: np.ndarray) -> np.ndarray:
    """Real roots in ``[0, 1]`` of the polynomials ``sum_k a[r, k] z^k`` (rows), NaN-padded ``(rows, d)``."""
    a = np.asarray(coefficients, dtype=float)
    rows, d = a.shape[0], a.shape[1] - 1
    roots = np.full((rows, max(d, 1)), np.nan + 0j)
    lead = a[:, -1]
    regular = np.abs(lead) > 1e-300
    if d >= 1 and np.any(regular):
        companion = np.zeros((int(regular.sum()), d, d))
        companion[:, 1:, :-1] = np.eye(d - 1)
        companion[:, :, -1] = -a[regular, :-1] / lead[regular, None]
        roots[regular, :d] = np.linalg.eigvals(companion)
    for r in np.flatnonzero(~regular):  # a lower degree than the basis: rare
        found = np.polynomial.polynomial.polyroots(a[r]) if np.any(a[r]) else np.zeros(0)
        roots[r, : found.size] = found
    keep = (np.abs(roots.imag) < 1e-12) & (roots.real >= 0) & (roots.real <= 1)
    return np.where(keep, roots.real, np.nan)


def top_derivatives(mesh: Mesh, profile: np.ndarray) -> np.ndarray:
    """``d_i``, the constant ``m``-th derivative (in ``tau``) of each interval's polynomial, ``(N, n)``."""
    Y = profile[mesh.interval_nodes()]  # (N, m + 1, n)
    return np.einsum("j,ijs->is", mesh.scheme.top_derivative, Y) / mesh.widths[:, None] ** mesh.ncol


def next_derivative(mesh: Mesh, profile: np.ndarray) -> np.ndarray:
    """``D_{i,s}``: the ``(m + 1)``-th derivative estimate per interval and state, ``(N, n)``."""
    d, h = top_derivatives(mesh, profile), mesh.widths
    span = 0.5 * np.roll(h, 1) + h + 0.5 * np.roll(h, -1)
    return np.abs(np.roll(d, -1, axis=0) - np.roll(d, 1, axis=0)) / span[:, None]


def interval_errors(mesh: Mesh, profile: np.ndarray) -> np.ndarray:
    """``e_i``: the estimated interpolation error in each interval, relative to the state ranges."""
    scale = np.ptp(profile, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    local = mesh.scheme.error_constant * mesh.widths ** (mesh.ncol + 1)
    return local * np.max(next_derivative(mesh, profile) / scale, axis=1)


def mesh_error(mesh: Mesh, profile: np.ndarray) -> float:
    """The estimated interpolation error of the collocation polynomials, relative to the state ranges."""
    return float(np.max(interval_errors(mesh, profile)))


def defect_errors(defects: np.ndarray, profile: np.ndarray) -> np.ndarray:
    """``e_i = max_{z, s} |h_i (y' - T f(y))_s(z)| / r_s`` from the collocation defects at the nodes of
    every interval (``(N, m + 1, n)``): the error the interval adds to the orbit, relative to the
    state ranges, estimated from how far the polynomial misses the ODE between its Gauss points. It
    sees what the derivative estimate cannot: a corner of the vector field (freeplay) that a coarse
    mesh steps over."""
    scale = np.ptp(profile, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    return np.max(np.abs(defects) / scale, axis=(1, 2))


def subintervals(errors: np.ndarray, ncol: int, tol: float | None = None) -> np.ndarray:
    """``n_i``: how many intervals each interval (of per-interval ``errors``) is worth at tolerance ``tol``.

    With ``e_i`` the largest error of the interval and its two neighbours (a corner of the vector
    field moves between intervals from one mesh to the next) and the design target ``tol / 4``
    (headroom): ``(e_i / target)^(1/(m+1))`` where the error is below the target (the smooth
    order), the more cautious ``(e_i / target)^(1/3)`` above it: near a corner, or where the mesh is
    still too coarse to see the solution's scale, the error falls only as ``h^2`` or ``h^3``. Without
    ``tol``, ``e_i^(1/(m+1))`` of each interval alone (the same placement, up to a constant).
    """
    if tol is None:
        return errors ** (1.0 / (ncol + 1))
    ratio = np.maximum.reduce([np.roll(errors, 1), errors, np.roll(errors, -1)]) / (tol / 4)
    return np.where(ratio > 1, ratio ** (1 / 3), ratio ** (1.0 / (ncol + 1)))


def required_intervals(mesh: Mesh, errors: np.ndarray, tol: float) -> int:
    """The number of intervals of a mesh meeting ``tol``, from the per-interval ``errors`` of ``mesh``
    (:func:`interval_errors` or :func:`defect_errors`): the sum of their :func:`subintervals`."""
    return int(np.ceil(np.sum(subintervals(errors, mesh.ncol, tol))))


def intervals_for(mesh: Mesh, errors: np.ndarray, tol: float) -> int:
    """The NTST for an orbit with per-interval ``errors`` on ``mesh`` and tolerance ``tol``: the
    :func:`required_intervals`, taken only where ``mesh`` misses ``tol`` or has over twice the
    intervals needed (else ``mesh``'s own), within ``[NTST_MIN, NTST_MAX]``, on the :func:`on_ladder`."""
    ntst = mesh.ntst
    need = required_intervals(mesh, errors, tol)
    if np.max(errors) > tol or need < ntst / 2:
        ntst = need
    return on_ladder(int(np.clip(ntst, NTST_MIN, NTST_MAX)))


def on_ladder(ntst: int) -> int:
    """``ntst`` rounded up to the ladder of mesh sizes (a tenth apart: 20, 22, 25, 28, 31, 35, ...), so
    that the systems built per size (defining systems, IPOPT correctors) are met again."""
    rung = NTST_MIN
    while rung < ntst:
        rung = int(np.ceil(rung * 1.1))
    return rung


def adapt_mesh(
    mesh: Mesh,
    profile: np.ndarray,
    ntst: int | None = None,
    errors: np.ndarray | None = None,
    tol: float | None = None,
) -> tuple[Mesh, np.ndarray]:
    """The mesh of ``ntst`` intervals (default: the same) equidistributing the :func:`subintervals` of
    the per-interval ``errors`` (default: :func:`interval_errors`) for ``tol``, and the profile
    interpolated onto it."""
    errors = interval_errors(mesh, profile) if errors is None else errors
    rho = subintervals(errors, mesh.ncol, tol) / mesh.widths
    mean = np.mean(rho)
    if not np.isfinite(mean) or mean <= 0:
        return mesh, profile
    rho = np.maximum(rho, DENSITY_FLOOR * mean)
    E = np.concatenate([[0.0], np.cumsum(rho * mesh.widths)])
    points = np.interp(np.linspace(0.0, E[-1], (ntst or mesh.ntst) + 1), E, mesh.points)
    points[0], points[-1] = 0.0, 1.0
    new = Mesh(points, mesh.ncol)
    return new, mesh.evaluate(profile, new.nodes)


def _read_only(a: np.ndarray) -> np.ndarray:
    """``a``, no longer writeable (a cached array shared by every caller)."""
    a.flags.writeable = False
    return a
