"""Sparse LU on a reused pattern gives the factors of a fresh factorisation bitwise; permutation
parities; matrices on fixed patterns; small systems dense end to end."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flutter_casadi.core import sparse


def _parity_by_inversions(perm) -> int:
    p = list(perm)
    inversions = sum(1 for i in range(len(p)) for j in range(i + 1, len(p)) if p[i] > p[j])
    return -1 if inversions % 2 else 1


def test_parity_of_every_small_permutation_and_of_long_cycles():
    for n in range(1, 7):
        for p in itertools.permutations(range(n)):
            assert sparse.permutation_parity(np.array(p)) == _parity_by_inversions(p)
    for n in (2, 3, 255, 256, 257, 1000):
        cycle = np.roll(np.arange(n), 1)  # one cycle of length n: sign (-1)^(n-1)
        assert sparse.permutation_parity(cycle) == (-1) ** (n - 1)
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = rng.permutation(60)
        assert sparse.permutation_parity(p) == _parity_by_inversions(p)


def _banded(rng, n: int, width: int = 3) -> sp.csc_matrix:
    A = sp.diags(
        [rng.standard_normal(n - abs(k)) for k in range(-width, width + 1)], range(-width, width + 1)
    )
    A = A.tolil()
    A[-1, :] = rng.standard_normal(n)  # a dense row and column, as the bordered Jacobians have
    A[:, -1] = rng.standard_normal((n, 1))
    return A.tocsc()


@pytest.mark.parametrize("permc_spec", ["MMD_AT_PLUS_A", "COLAMD"])
def test_reused_ordering_gives_the_fresh_factorisation_bitwise(permc_spec):
    rng = np.random.default_rng(1)
    first = _banded(rng, 300)
    sparse.sparse_lu(first, permc_spec=permc_spec)  # the pattern's ordering, computed once
    b = rng.standard_normal(300)
    for _ in range(3):
        A = sparse.with_pattern(sparse.csc_template(first.indices, first.indptr, first.shape),
                                rng.standard_normal(first.nnz))  # fmt: skip
        lu, fresh = sparse.sparse_lu(A, permc_spec=permc_spec), spla.splu(A, permc_spec=permc_spec)
        assert isinstance(lu, sparse._Reordered)
        np.testing.assert_array_equal(lu.solve(b), fresh.solve(b))
        np.testing.assert_array_equal(lu.solve(b, "T"), fresh.solve(b, "T"))
        np.testing.assert_array_equal(lu.perm_c, fresh.perm_c)
        expected = np.linalg.slogdet(A.toarray())[0]
        assert sparse.lu_sign(lu) == expected == sparse.determinant_sign(A, permc_spec=permc_spec)


def test_with_pattern_shares_the_pattern_and_keeps_complex_values():
    template = sparse.csc_template(np.array([0, 0, 1]), np.array([0, 1, 3]), (2, 2))
    A = sparse.with_pattern(template, np.array([1.0, 2.0, 3.0]))
    B = sparse.with_pattern(template, np.array([1j, 2.0, 3.0]))
    np.testing.assert_array_equal(A.toarray(), [[1.0, 2.0], [0.0, 3.0]])
    assert B.dtype == complex and A.indices is template.indices and not template.data.any()
    with pytest.raises(ValueError):
        sparse.with_pattern(template, np.zeros(2))
    with pytest.raises(ValueError):
        sparse.csc_template(np.array([1, 0]), np.array([0, 2]), (2, 1))  # unsorted rows
    with pytest.raises(ValueError):
        sparse.csc_template(np.array([1, 1]), np.array([0, 2]), (2, 1))  # a duplicate


def test_small_systems_are_dense_whatever_their_type():
    rng = np.random.default_rng(2)
    A = rng.standard_normal((5, 5))
    b = rng.standard_normal(5)
    for given in (A, sp.csc_matrix(A)):
        solve, sign = sparse.factorize(given, with_sign=True)
        np.testing.assert_allclose(solve(b), np.linalg.solve(A, b), rtol=1e-14)
        assert sign == np.linalg.slogdet(A)[0] == sparse.determinant_sign(given)
    bordered = sparse.with_row(A[:4], b)
    assert isinstance(bordered, np.ndarray) and np.array_equal(bordered, np.vstack([A[:4], b]))
    np.testing.assert_array_equal(sparse.with_row(sp.csc_matrix(A[:4]), b).toarray(), bordered)


@pytest.mark.parametrize("size", [20, 400])  # dense below DENSE_LIMIT, SuperLU above
def test_log_determinant_against_numpy(size):
    """Sign and log |det| from the LU of a random sparse matrix, against numpy's slogdet; a singular
    matrix gives (0, -inf)."""
    rng = np.random.default_rng(size)
    A = (sp.random(size, size, density=0.05, random_state=rng) + sp.identity(size) * 0.3).tocsc()
    sign, log_abs = sparse.log_determinant(A)
    expected_sign, expected_log = np.linalg.slogdet(A.toarray())
    assert sign == expected_sign and log_abs == pytest.approx(expected_log, rel=1e-12, abs=1e-9)
    singular = A.tolil()
    singular[:, 0] = 0.0
    assert sparse.log_determinant(singular.tocsc())[0] == 0.0


def test_orderings_kept_are_bounded_in_nonzeros(monkeypatch):
    """Patterns of growing size (meshes refined in turn) keep at most ``ORDERING_ENTRIES_KEPT``
    nonzeros of orderings, the latest always; it is reused, an evicted one computed again."""
    monkeypatch.setattr(sparse, "_orderings", type(sparse._orderings)())
    monkeypatch.setattr(sparse, "ORDERING_ENTRIES_KEPT", 20_000, raising=False)
    rng = np.random.default_rng(2)
    matrices = [_banded(rng, n) for n in range(200, 1400, 100)]  # 2.4k to 16.8k nonzeros each
    for A in matrices:
        sparse.sparse_lu(A)
        kept = [o for orderings in sparse._orderings.values() for o in orderings]
        assert sum(o.gather.size for o in kept) <= max(20_000, A.nnz)
    assert isinstance(sparse.sparse_lu(matrices[-1]), sparse._Reordered)
    assert not isinstance(sparse.sparse_lu(matrices[0]), sparse._Reordered)
