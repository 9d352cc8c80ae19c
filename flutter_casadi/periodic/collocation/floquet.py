"""Floquet multipliers from the collocation Jacobian, by condensation and a periodic Schur form.

Condensation. With ``T`` and ``lambda`` fixed, the linearised collocation equations of interval
``i`` read ``A_i dy_i + B_i dw_i + C_i dy_{i+1} = 0`` (``dy_i`` the mesh-point values, ``dw_i`` the
``n (m - 1)`` interior node values). With ``Q_i = [Q_i', Q_i'']`` a full QR basis of ``B_i``, the last
``n`` rows of ``Q_i^T`` annihilate ``B_i`` and leave ``E_i dy_{i+1} = F_i dy_i``, with
``E_i = Q_i''^T C_i`` and ``F_i = -Q_i''^T A_i``, i.e. the transfer matrix ``M_i = E_i^-1 F_i`` of the
discretised variational equation across the interval. The monodromy matrix is
``M = M_{N-1} ... M_1 M_0``; its eigenvalues are the Floquet multipliers, one of them (the trivial
one) equal to 1 up to the discretisation error.

Periodic Schur. On stiff orbits the multipliers span tens of decades, and the eigenvalues of the
formed product ``M`` lose every multiplier below ``eps |M|`` (about 1e-16 relative to the largest).
:func:`product_eigenvalues` never forms it: orthogonal ``Z_k`` (``Z_K = Z_0``) bring the sequence to
``R_k = Z_{k+1}^T M_k Z_k``, upper triangular for ``k < K - 1`` and quasi-triangular (real Schur)
for ``k = K - 1`` (Bojanczyk, Golub and Van Dooren 1992: a periodic Hessenberg-triangular
reduction, then implicitly shifted Francis steps whose bulge is chased through every factor). Each
transformation is backward stable factor by factor, so a real multiplier is the product of
diagonal entries ``prod_k R_k[q, q]`` (accumulated in logarithms) and keeps its relative accuracy
however small it is; a complex pair comes from the product of the 2 x 2 diagonal blocks.

To save work, consecutive transfer matrices are first multiplied in groups while the product of
their condition numbers stays below ``GROUP_CONDITION``: forming a product of condition ``c``
perturbs its smallest singular direction by about ``c eps`` relatively, a loss bounded per group.

The grouping and the periodic Schur iteration run in C where a compiler is present
(:mod:`.periodic_schur_c`: the same steps, microseconds instead of milliseconds of Python per orbit);
the Python functions below are the reference and the fallback.
"""

from __future__ import annotations

import numpy as np

from ...errors import ConvergenceError
from . import periodic_schur_c

EPS = np.finfo(float).eps
GROUP_CONDITION = 1e6
MAX_SWEEPS_PER_EIGENVALUE = 40
FORMED_PRODUCT_CONDITION = 1e8  # below it, the formed product's eigenvalues lose at most ~1e-8


def transfer_matrices(blocks: np.ndarray, n: int) -> np.ndarray:
    """The condensed transfer matrices ``M_i`` ``(N, n, n)`` of interval Jacobians ``(N, n m, n (m + 1))``."""
    lib = periodic_schur_c.library()
    if lib is not None and n <= periodic_schur_c.MAX_STATES and blocks[0].size <= periodic_schur_c.MAX_BLOCK:
        blocks = np.ascontiguousarray(blocks, dtype=float)
        out = np.empty((blocks.shape[0], n, n))
        status = lib.transfer_matrices(blocks, blocks.shape[0], blocks.shape[1], blocks.shape[2], n, out)
        if status > 0:
            raise np.linalg.LinAlgError("Singular matrix")
        if status == 0:
            return out
    return transfer_matrices_python(blocks, n)


def transfer_matrices_python(blocks: np.ndarray, n: int) -> np.ndarray:
    """:func:`transfer_matrices` in numpy (the reference of the C code; its fallback)."""
    A, B, C = blocks[:, :, :n], blocks[:, :, n:-n], blocks[:, :, -n:]
    if B.shape[2]:
        Q, _ = np.linalg.qr(B, mode="complete")
        Q2t = np.swapaxes(Q[:, :, B.shape[2] :], 1, 2)
        A, C = Q2t @ A, Q2t @ C
    return -np.linalg.solve(C, A)


def group_factors(factors: np.ndarray, bound: float = GROUP_CONDITION) -> np.ndarray:
    """Consecutive factors multiplied together while the product of their condition numbers <= ``bound``."""
    conds = np.linalg.cond(factors)
    groups, current, c = [], factors[0], conds[0]
    for M, ck in zip(factors[1:], conds[1:], strict=True):
        if c * ck <= bound:
            current, c = M @ current, c * ck
        else:
            groups.append(current)
            current, c = M, ck
    groups.append(current)
    return np.array(groups)


def grouped_product(factors: np.ndarray, bound: float = GROUP_CONDITION) -> tuple[np.ndarray, np.ndarray]:
    """``(groups, product)``: :func:`group_factors` and the product of the groups (later ones on the left)."""
    factors = np.ascontiguousarray(factors, dtype=float)
    lib = periodic_schur_c.library()
    K, n = factors.shape[0], factors.shape[1]
    if lib is None or n > periodic_schur_c.MAX_STATES:
        groups = group_factors(factors, bound)
        product = groups[0]
        for M in groups[1:]:
            product = M @ product
        return groups, product
    conds = np.empty(K)
    lib.condition_numbers(factors, K, n, conds)
    groups, product = np.empty_like(factors), np.empty((n, n))
    count = lib.group_factors(factors, conds, K, n, bound, groups, product)
    return groups[:count], product


def floquet_multipliers(blocks: np.ndarray, n: int) -> np.ndarray:
    """The Floquet multipliers of the orbit whose interval Jacobians are ``blocks``, by decreasing modulus.

    Where the monodromy product is well conditioned (``cond < FORMED_PRODUCT_CONDITION``: the
    multipliers span less than about eight decades) its eigenvalues are as accurate as the periodic
    Schur form's and far cheaper; otherwise the periodic Schur form decides. Should the periodic QR
    iteration not converge (clustered multipliers can stall it), the eigenvalues of the formed
    product are returned: exact for the multipliers near the unit circle that decide stability.
    """
    groups, product = grouped_product(transfer_matrices(blocks, n))
    formed = bool(np.all(np.isfinite(product)))  # (it overflows near a homoclinic orbit)
    if formed and np.linalg.cond(product) < FORMED_PRODUCT_CONDITION:
        mu = np.linalg.eigvals(product)  # every multiplier to about cond * eps relative: ample here
    else:
        try:
            mu = product_eigenvalues(groups)
        except ConvergenceError:
            mu = np.linalg.eigvals(product) if formed else _normalised_product_eigenvalues(groups)
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def _normalised_product_eigenvalues(groups: np.ndarray) -> np.ndarray:
    """The eigenvalues of the product of ``groups`` (later ones on the left) where it overflows: the
    product formed with each partial product scaled to unit norm, its eigenvalues scaled back (to
    rounding relative to the largest; those beyond the floating-point range infinite)."""
    product, log_scale = np.eye(groups.shape[1]), 0.0
    for M in groups:
        product = M @ product
        norm = np.linalg.norm(product)
        product, log_scale = product / norm, log_scale + np.log(norm)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.linalg.eigvals(product) * np.exp(log_scale)


def liouville_product(mesh, profile: np.ndarray, period: float, divergence, p: np.ndarray) -> float:
    """``exp(T int_0^1 tr f_y(y(tau)) dtau)``, the product of all Floquet multipliers (Liouville's
    formula), by the mesh's Gauss rule on the collocation polynomial ``profile``; ``divergence`` is
    ``(y, p) -> tr f_y`` evaluated column by column."""
    scheme = mesh.scheme
    tau = (mesh.points[:-1, None] + mesh.widths[:, None] * scheme.gauss[None, :]).ravel()
    weights = (mesh.widths[:, None] * scheme.weights[None, :]).ravel()
    values = np.asarray(divergence(mesh.evaluate(profile, tau).T, p)).ravel()
    with np.errstate(over="ignore"):
        return float(np.exp(period * np.dot(weights, values)))


def trivial_index(multipliers: np.ndarray) -> int:
    """Index of the trivial multiplier (the one nearest 1)."""
    return int(np.argmin(np.abs(multipliers - 1.0)))


# --- the periodic Schur form ---------------------------------------------------------------------
def product_eigenvalues(factors: np.ndarray) -> np.ndarray:
    """Eigenvalues of ``factors[K-1] @ ... @ factors[0]`` without forming the product (periodic QR),
    in C when it is compiled (:mod:`.periodic_schur_c`), else :func:`product_eigenvalues_python`."""
    A = np.array(factors, dtype=float, order="C")
    if A.ndim != 3 or A.shape[1] != A.shape[2]:
        raise ValueError("factors must be an array (K, n, n)")
    lib = periodic_schur_c.library()
    if lib is None or A.shape[1] > periodic_schur_c.MAX_STATES:
        return product_eigenvalues_python(A)
    K, n = A.shape[:2]
    re, im = np.zeros(n), np.zeros(n)
    if lib.periodic_schur_eigenvalues(A, K, n, MAX_SWEEPS_PER_EIGENVALUE, re, im) != 0:
        raise ConvergenceError("periodic QR: no convergence of the Floquet multipliers")
    return re + 1j * im


def product_eigenvalues_python(factors: np.ndarray) -> np.ndarray:
    """:func:`product_eigenvalues` in numpy (the reference of the C code; its fallback)."""
    A = np.array(factors, dtype=float)
    if A.ndim != 3 or A.shape[1] != A.shape[2]:
        raise ValueError("factors must be an array (K, n, n)")
    n = A.shape[1]
    _hessenberg_triangular(A)
    H = A[-1]
    found: list[complex] = []
    hi, sweeps = n, 0
    while hi > 0:
        lo = _window_start(H, hi)
        if hi - lo == 1:
            found.append(_diagonal_product(A, hi - 1))
            hi, sweeps = hi - 1, 0
            continue
        sweeps += 1
        if sweeps > MAX_SWEEPS_PER_EIGENVALUE:
            raise ConvergenceError("periodic QR: no convergence of the Floquet multipliers")
        if hi - lo == 2:
            pair, x = _two_by_two(A, lo)
            if pair is not None:
                found.extend(pair)
                hi, sweeps = hi - 2, 0
                continue
        else:
            x = _double_shift_column(A, lo, hi, exceptional=sweeps % 10 == 0)
        _francis_sweep(A, lo, hi, x)
    return np.array(found[::-1], dtype=complex)


def _householder(x: np.ndarray) -> np.ndarray:
    """Orthogonal symmetric ``G`` with ``G x = -sign(x_0) |x| e_1``."""
    v = np.array(x, dtype=float)
    norm = np.linalg.norm(v)
    if norm == 0.0:
        return np.eye(v.size)
    v[0] += np.copysign(norm, v[0])
    return np.eye(v.size) - 2.0 * np.outer(v, v) / (v @ v)


def _transform(A: np.ndarray, rows: slice, G: np.ndarray, lo: int, hi: int) -> None:
    """Apply ``G`` at position 0 on indices ``rows`` and restore the triangular factors around the cycle.

    ``A_{K-1} <- G^T A_{K-1}``, ``A_0 <- A_0 G``; each triangular factor then gets a bulge in its
    diagonal block ``rows``, removed by the QR factor ``Q`` of that block, which moves on to the next
    factor (``A_k <- Q^T A_k``, ``A_{k+1} <- A_{k+1} Q``); the last ``Q`` lands on ``A_{K-1}``.
    Only the active window ``[lo, hi)`` is updated (eigenvalues need no more).
    """
    K = A.shape[0]
    A[K - 1, rows, lo:hi] = G.T @ A[K - 1, rows, lo:hi]
    for k in range(K - 1):
        A[k, lo:hi, rows] = A[k, lo:hi, rows] @ G
        G = np.linalg.qr(A[k, rows, rows])[0]
        A[k, rows, lo:hi] = G.T @ A[k, rows, lo:hi]
        A[k, rows, rows] = np.triu(A[k, rows, rows])
    A[K - 1, lo:hi, rows] = A[K - 1, lo:hi, rows] @ G


def _hessenberg_triangular(A: np.ndarray) -> None:
    """Reduce in place to ``A_0..A_{K-2}`` upper triangular and ``A_{K-1}`` upper Hessenberg."""
    K, n, _ = A.shape
    for j in range(n - 1):
        for k in range(K - 1):
            G = _householder(A[k, j:, j])
            A[k, j:, :] = G @ A[k, j:, :]
            A[k + 1, :, j:] = A[k + 1, :, j:] @ G
            A[k, j + 1 :, j] = 0.0
        G = _householder(A[K - 1, j + 1 :, j])
        A[K - 1, j + 1 :, :] = G @ A[K - 1, j + 1 :, :]
        A[0, :, j + 1 :] = A[0, :, j + 1 :] @ G
        A[K - 1, j + 2 :, j] = 0.0
    for k in range(K - 1):
        A[k] = np.triu(A[k])


def _window_start(H: np.ndarray, hi: int) -> int:
    """Start of the unreduced Hessenberg window ending at ``hi``, zeroing a negligible subdiagonal."""
    for q in range(hi - 1, 0, -1):
        s = abs(H[q - 1, q - 1]) + abs(H[q, q])
        if s == 0.0:
            s = np.linalg.norm(H[:hi, :hi])
        if abs(H[q, q - 1]) <= EPS * s:
            H[q, q - 1] = 0.0
            return q
    return 0


def _diagonal_product(A: np.ndarray, q: int) -> complex:
    """``prod_k A_k[q, q]``, accumulated in logarithms (a real eigenvalue of any magnitude)."""
    d = A[:, q, q]
    if np.any(d == 0.0):
        return 0.0
    with np.errstate(over="ignore", under="ignore"):
        return float(np.prod(np.sign(d)) * np.exp(np.sum(np.log(np.abs(d)))))


def _scaled_product(blocks) -> tuple[np.ndarray, float]:
    """``(P, s)`` with ``prod blocks = exp(s) P``, ``|P| = 1`` (later blocks multiply from the left)."""
    P, s = None, 0.0
    for B in blocks:
        P = B.copy() if P is None else B @ P
        c = np.linalg.norm(P)
        if c == 0.0:
            return P, -np.inf
        P, s = P / c, s + np.log(c)
    return P, s


def _two_by_two(A: np.ndarray, lo: int):
    """A 2 x 2 window: its complex pair, or (real eigenvalues) the first column of a single shift."""
    w = slice(lo, lo + 2)
    P, s = _scaled_product([A[k, w, w] for k in range(A.shape[0])])
    tr, det = np.trace(P), np.linalg.det(P)
    disc = tr * tr / 4 - det
    if disc < 0:
        with np.errstate(over="ignore", under="ignore"):
            pair = np.exp(s) * np.array([tr / 2 + 1j * np.sqrt(-disc), tr / 2 - 1j * np.sqrt(-disc)])
        return list(pair), None
    roots = tr / 2 + np.array([1.0, -1.0]) * np.sqrt(disc)
    shift = roots[np.argmin(np.abs(roots - P[1, 1]))]
    return None, np.array([P[0, 0] - shift, P[1, 0]])


def _double_shift_column(A: np.ndarray, lo: int, hi: int, exceptional: bool) -> np.ndarray:
    """First column of ``(P - s1)(P - s2)`` (shifts: eigenvalues of the trailing 2 x 2 of ``P``), scaled.

    The leading and trailing blocks of ``P`` may differ by hundreds of decades: each is kept as a
    unit-norm matrix with a log scale, and the three terms of the column are combined relative to
    the larger of the two scales, so that nothing overflows.
    """
    K = A.shape[0]
    H = A[K - 1] / np.linalg.norm(A[K - 1, lo:hi, lo:hi])
    lead, trail = slice(lo, lo + 2), slice(hi - 3, hi)
    L, s_lead = _scaled_product([A[k, lead, lead] for k in range(K - 1)]) if K > 1 else (np.eye(2), 0.0)
    Tt, s_trail = _scaled_product([A[k, trail, trail] for k in range(K - 1)]) if K > 1 else (np.eye(3), 0.0)
    Pt = H[hi - 2 : hi, hi - 3 : hi] @ Tt[:, 1:]
    if exceptional:  # LAPACK's ad hoc shifts, against the rare cycles of the standard ones
        gap = abs(Pt[1, 0]) + abs(H[hi - 2, hi - 3] * Tt[0, 0])
        h = 0.75 * gap + Pt[1, 1]
        trace, det = 2.0 * h, h * h + 0.4375 * gap * gap
    else:
        trace, det = np.trace(Pt), np.linalg.det(Pt)
    p1 = H[lo : lo + 2, lo] * L[0, 0]
    p2 = H[lo : lo + 3, lo : lo + 2] @ (L @ p1)
    g = np.exp(-abs(s_lead - s_trail))  # <= 1: the ratio of the smaller scale to the larger
    e1 = np.array([1.0, 0.0, 0.0])
    if s_lead >= s_trail:  # x / exp(2 s_lead)
        return p2 - trace * g * np.append(p1, 0.0) + det * g * g * e1
    return p2 * g * g - trace * g * np.append(p1, 0.0) + det * e1  # x / exp(2 s_trail)


def _francis_sweep(A: np.ndarray, lo: int, hi: int, x: np.ndarray) -> None:
    """One implicitly shifted QR sweep on the window ``[lo, hi)``: introduce the bulge, chase it out."""
    r = x.size - 1
    _transform(A, slice(lo, lo + r + 1), _householder(x), lo, hi)
    H = A[-1]
    for i in range(lo, hi - 2):
        rows = slice(i + 1, min(i + r + 2, hi))
        _transform(A, rows, _householder(H[rows, i]), lo, hi)
        H[rows.start + 1 : rows.stop, i] = 0.0
