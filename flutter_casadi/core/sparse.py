"""Sparse linear algebra of the solvers: bordered matrices, LU factorisations and determinant signs.

Every linear solve of the engine and of the defining systems goes through :func:`factorize`:
SuperLU (scipy) on sparse systems, LAPACK on small ones (up to :data:`DENSE_LIMIT` unknowns, given as
scipy matrices or numpy arrays), with a check that the solution is finite. A matrix that knows its
block structure offers a factorisation of its own as its attribute ``structured_lu`` (called with
the LU options; it returns an object with ``solve(b)`` and ``sign()``, or None to decline): the
bordered collocation Jacobian does (:mod:`flutter_casadi.periodic.collocation.condensation`). The
sign of ``det A`` (the branch point test) comes from the same factorisation (:func:`factorize`
``with_sign``), from ``U``'s diagonal and the parities of the row and column permutations.

The solvers' matrices keep their sparsity pattern from one step to the next (the collocation
Jacobian's is fixed by ``NTST`` and ``NCOL``), and SuperLU's fill-reducing column ordering depends
on the pattern alone: :func:`sparse_lu` computes it once per pattern and factorises later matrices
of that pattern with their columns already in that order (``permc_spec="NATURAL"``), which gives
the very factors and solutions of a full ``splu`` (bitwise) without the ordering's cost. The most
recent orderings are kept, up to :data:`ORDERINGS_KEPT` patterns and :data:`ORDERING_ENTRIES_KEPT`
nonzeros in all.
:func:`with_pattern` makes scipy matrices on a known pattern without scipy's checks of it.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

# Minimum degree on A^T + A with partial pivoting: on the bordered collocation Jacobians (banded
# blocks, dense rows and columns) a third of COLAMD's fill, and a tenth on the extended systems of
# cycle bifurcations, at the same backward error (natural order fills the extended systems densely)
LU_DEFAULTS: Mapping[str, Any] = {"permc_spec": "MMD_AT_PLUS_A"}
DENSE_LIMIT = 60  # systems up to this size are factorised dense (LAPACK), whatever their type
ORDERINGS_KEPT = 32  # column orderings remembered (patterns: meshes, defining systems)
# and their nonzeros at most (about 24 bytes each kept: the pattern, its permuted copy and the gather;
# a torus system of 18 states at NTST 345 has 11 million), the most recent always kept
ORDERING_ENTRIES_KEPT = 20_000_000


def to_csc(m: ca.DM) -> sp.csc_matrix:
    """A CasADi DM (sparse) as a scipy CSC matrix, structural zeros kept out."""
    m = ca.DM(m)
    colind, row = m.sparsity().get_ccs()
    return sp.csc_matrix((np.asarray(m.nonzeros()).ravel(), row, colind), shape=m.shape)


def csc_template(indices: np.ndarray, indptr: np.ndarray, shape: tuple[int, int]) -> sp.csc_matrix:
    """A CSC matrix of the pattern ``(indices, indptr)`` (sorted, no duplicates; checked here, once),
    for :func:`with_pattern`."""
    zeros = np.broadcast_to(0.0, len(indices))  # the values are never read: no memory for them
    pattern = (np.asarray(indices, np.int32), np.asarray(indptr, np.int32))
    template = sp.csc_matrix((zeros, *pattern), shape=shape)
    template.check_format(full_check=True)
    if not template.has_canonical_format:
        raise ValueError("csc_template: the pattern has unsorted or duplicate row indices")
    return template


def with_pattern(template: sp.csc_matrix, data: np.ndarray) -> sp.csc_matrix:
    """A new matrix on ``template``'s pattern (shared, never modified) holding ``data``.

    A shallow copy with its own ``data``: what ``csc_matrix((data, indices, indptr))`` makes, without
    scanning the pattern again (a few microseconds instead of tens).
    """
    matrix = object.__new__(type(template))
    matrix.__dict__.update(template.__dict__)
    data = np.asarray(data)
    matrix.data = data if data.dtype.kind in "fc" else data.astype(float)
    if matrix.data.shape != template.data.shape:
        raise ValueError(f"with_pattern: {matrix.data.size} values for {template.data.size} entries")
    return matrix


def unit(size: int, index: int) -> np.ndarray:
    """The ``index``-th unit vector of length ``size`` (``index`` may count from the end)."""
    e = np.zeros(size)
    e[index] = 1.0
    return e


def with_row(A: sp.spmatrix | np.ndarray, row: np.ndarray) -> sp.csc_matrix | np.ndarray:
    """``[A; row^T]`` in CSC, ``row`` dense (every entry kept): one pass over ``A``'s entries; a
    dense array stays dense."""
    if not sp.issparse(A):
        return np.vstack([np.asarray(A, dtype=float), np.asarray(row, dtype=float).ravel()])
    A = A.tocsc()
    m, n = A.shape
    ends = A.indptr[1:]
    data = np.insert(A.data, ends, np.asarray(row, dtype=float).ravel())
    indices = np.insert(A.indices, ends, m)
    return sp.csc_matrix((data, indices, A.indptr + np.arange(n + 1)), shape=(m + 1, n))


def factorize(A: sp.spmatrix | np.ndarray, with_sign: bool = False, **lu_options: Any):
    """``b -> A^-1 b`` from one LU factorisation (sparse SuperLU; small systems dense, solved per call);
    with ``with_sign``, the pair ``(solve, sign det A)``.

    ``lu_options`` are ``scipy.sparse.linalg.splu``'s (``permc_spec``, ``diag_pivot_thresh``) over
    :data:`LU_DEFAULTS`. Raises ``ValueError`` (or SuperLU's ``RuntimeError``) on a singular or
    non-finite ``A``; the returned solve raises ``ValueError`` on a non-finite solution.
    """
    if A.shape[0] <= DENSE_LIMIT:
        Ad = A.toarray() if sp.issparse(A) else np.asarray(A, dtype=float)
        if not np.all(np.isfinite(Ad)):
            raise ValueError("non-finite Jacobian")
        solve = _checked(lambda b: _dense_solve(Ad, b))
        return (solve, float(np.linalg.slogdet(Ad)[0])) if with_sign else solve
    lu = _structured(A, lu_options) or sparse_lu(A, **lu_options)
    return (_checked(lu.solve), lu_sign(lu)) if with_sign else _checked(lu.solve)


def _structured(A, lu_options: Mapping[str, Any]):
    """The factorisation ``A.structured_lu(lu_options)`` offers (a matrix that knows its block structure:
    the bordered collocation Jacobian, condensed by intervals), or None (then SuperLU on ``A``)."""
    structured = getattr(A, "structured_lu", None)
    return None if structured is None else structured(lu_options)


class _Ordering:
    """A pattern's fill-reducing column order: ``A[:, order]`` is factorised in natural order."""

    def __init__(self, A: sp.csc_matrix, lu: spla.SuperLU):
        self.indices, self.indptr = A.indices, A.indptr  # the pattern (identity checked first)
        self.order = np.argsort(lu.perm_c)  # SuperLU puts column j at perm_c[j]
        self.parity = permutation_parity(self.order)
        permuted = A[:, self.order]  # the data gather that permutes the columns, and the result's pattern
        marker = sp.csc_matrix((np.arange(A.nnz, dtype=float), A.indices, A.indptr), shape=A.shape)
        self.gather = marker[:, self.order].data.astype(np.intp)
        self.template = csc_template(permuted.indices, permuted.indptr, A.shape)

    def matches(self, A: sp.csc_matrix) -> bool:
        if A.indices is self.indices and A.indptr is self.indptr:
            return True
        return np.array_equal(A.indptr, self.indptr) and np.array_equal(A.indices, self.indices)


class _Reordered:
    """SuperLU's factors of ``A[:, order]`` presented as those of ``A`` (``solve``, ``perm_c``, sign)."""

    def __init__(self, lu: spla.SuperLU, ordering: _Ordering):
        self.lu, self.ordering = lu, ordering
        self.shape, self.nnz = lu.shape, lu.nnz

    L = property(lambda self: self.lu.L)
    U = property(lambda self: self.lu.U)
    perm_r = property(lambda self: self.lu.perm_r)

    @property
    def perm_c(self) -> np.ndarray:
        perm = np.empty_like(self.ordering.order)
        perm[self.ordering.order] = np.arange(perm.size)
        return perm

    def solve(self, b: np.ndarray, trans: str = "N") -> np.ndarray:
        """``A^-1 b`` (``trans="T"``: ``A^-T b``); ``A = B Q^T`` with ``B = A[:, order]`` factorised."""
        order = self.ordering.order
        if trans != "N":
            return self.lu.solve(np.asarray(b)[order], trans)
        y = self.lu.solve(b)
        x = np.empty_like(y)
        x[order] = y
        return x

    def sign(self) -> float:
        """``sign det A = sign det B * sign(order)``."""
        lu = self.lu
        return (
            _u_sign(lu) * permutation_parity(lu.perm_r) * permutation_parity(lu.perm_c) * self.ordering.parity
        )


_orderings: OrderedDict[tuple, list[_Ordering]] = OrderedDict()
_orderings_lock = threading.Lock()


def sparse_lu(A: sp.spmatrix, **lu_options: Any) -> spla.SuperLU | _Reordered:
    """SuperLU's factorisation of ``A`` with ``lu_options`` over :data:`LU_DEFAULTS`.

    The column ordering of a pattern seen before is reused (see the module docstring): the factors
    are then those of ``A`` with its columns permuted, and the returned object's ``solve`` and
    ``perm_c`` are ``A``'s.
    """
    options = {**LU_DEFAULTS, **lu_options}
    A = A if isinstance(A, sp.csc_matrix) else sp.csc_matrix(A)
    spec = options.get("permc_spec")
    if spec == "NATURAL" or A.shape[0] != A.shape[1]:
        return spla.splu(A, **options)
    A.sum_duplicates()  # what splu does first (a flag check on the solvers' canonical matrices)
    key = (A.shape, A.nnz, tuple(sorted((k, str(v)) for k, v in options.items())))
    with _orderings_lock:
        ordering = next((o for o in _orderings.get(key, []) if o.matches(A)), None)
    if ordering is None:
        lu = spla.splu(A, **options)
        found = _Ordering(A, lu)
        with _orderings_lock:  # threads of one process (a Dask worker's) share the cache
            _orderings.setdefault(key, []).append(found)
            _orderings.move_to_end(key)
            while sum(map(len, _orderings.values())) > ORDERINGS_KEPT or (
                len(_orderings) > 1
                and sum(o.gather.size for kept in _orderings.values() for o in kept) > ORDERING_ENTRIES_KEPT
            ):
                _orderings.popitem(last=False)
        return lu
    permuted = with_pattern(ordering.template, A.data[ordering.gather])
    natural = {**options, "permc_spec": "NATURAL"}
    return _Reordered(spla.splu(permuted, **natural), ordering)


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


def solve_sparse(A: sp.spmatrix | np.ndarray, b: np.ndarray, **lu_options: Any) -> np.ndarray:
    """``A^-1 b`` by sparse LU (dense for small systems); raises on singular ``A``."""
    return factorize(A, **lu_options)(b)


def determinant_sign(A: sp.spmatrix | np.ndarray, **lu_options: Any) -> float:
    """``sign(det A)`` from an LU factorisation (0 when singular)."""
    if A.shape[0] <= DENSE_LIMIT:
        sign, _ = np.linalg.slogdet(A.toarray() if sp.issparse(A) else np.asarray(A, dtype=float))
        return float(sign)
    try:
        return lu_sign(_structured(A, lu_options) or sparse_lu(A, **lu_options))
    except RuntimeError:
        return 0.0


def log_determinant(A: sp.spmatrix | np.ndarray, **lu_options: Any) -> tuple[float, float]:
    """``(sign det A, log |det A|)`` from an LU factorisation of ``A`` itself (the structured one where
    ``A`` offers it; ``(0, -inf)`` when singular): ``|det A| = prod |U_ii|``, the sign that of the pivots
    and both permutations."""
    if A.shape[0] <= DENSE_LIMIT:
        sign, log_abs = np.linalg.slogdet(A.toarray() if sp.issparse(A) else np.asarray(A, dtype=float))
        return float(sign), float(log_abs)
    try:
        lu = _structured(A, lu_options) or sparse_lu(A, **lu_options)
    except RuntimeError:
        return 0.0, -np.inf
    return lu_sign(lu), lu_log_abs(lu)


def lu_log_abs(lu) -> float:
    """``log |det A|`` from ``P_r A P_c = L U``: ``sum log |U_ii|``, or the ``log_abs()`` of a
    factorisation that has one (a structured LU)."""
    if hasattr(lu, "log_abs"):
        return float(lu.log_abs())
    with np.errstate(divide="ignore"):
        return float(np.sum(np.log(np.abs(lu.U.diagonal()))))


def lu_sign(lu) -> float:
    """``sign det A`` from ``P_r A P_c = L U`` (``L`` unit lower triangular), or from the ``sign()`` of
    a factorisation that has one (a reused ordering, a structured LU)."""
    if not isinstance(lu, spla.SuperLU):
        return float(lu.sign())
    return float(_u_sign(lu) * permutation_parity(lu.perm_r) * permutation_parity(lu.perm_c))


def _u_sign(lu: spla.SuperLU) -> float:
    return float(np.prod(np.sign(lu.U.diagonal())))


def permutation_parity(perm: np.ndarray) -> int:
    """Sign of a permutation, ``(-1)^(n - cycles)``, counting its cycles in ``O(n log n)`` numpy work:
    every index takes the smallest index of its cycle by pointer doubling, and each cycle has one
    index that is its own smallest."""
    p = np.asarray(perm, dtype=np.intp)
    n = p.size
    index = np.arange(n)
    if np.array_equal(p, index):
        return 1
    low, jump, reach = index, p, 1  # low[i] = min over p^k(i), k < reach; jump = p^reach
    while reach < n:
        low = np.minimum(low, low[jump])
        jump = jump[jump]
        reach *= 2
    cycles = np.count_nonzero(low == index)
    return -1 if (n - cycles) % 2 else 1
