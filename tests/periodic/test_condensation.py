"""The condensed LU of the bordered collocation Jacobian: the solutions, determinant signs and
moduli of a dense factorisation, and SuperLU on the whole when an interval cannot be condensed."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_casadi.core import sparse
from flutter_casadi.model.library import load_model
from flutter_casadi.periodic.collocation import condensation
from flutter_casadi.periodic.collocation.mesh import Mesh
from flutter_casadi.periodic.collocation.system import CollocationSystem

needs_library = pytest.mark.skipif(condensation.library() is None, reason="no C compiler")


def _system_and_point(model_name: str, param: str, ntst: int, ncol: int, seed: int):
    model = load_model(model_name)
    system = CollocationSystem(model, param, ntst, ncol)
    lay = system.layout
    mesh = Mesh.uniform(ntst, ncol)
    rng = np.random.default_rng(seed)
    phase = 2 * np.pi * mesh.nodes[:, None] * np.arange(1, model.n_states + 1)[None, :]
    profile = 1e-2 * np.cos(phase) + 1e-3 * rng.standard_normal((mesh.n_nodes, model.n_states))
    u = lay.pack(profile, 0.4, model.params[param] + 0.01)
    data = lay.pack_data(mesh, model.parameter_vector(), profile + 1e-3 * rng.standard_normal(profile.shape))
    return system, u, data, rng


@needs_library
@pytest.mark.parametrize(
    ("model_name", "param", "ntst", "ncol"),
    [("basic-freeplay", "K_theta", 12, 4), ("basic-freeplay", "K_theta", 7, 2), ("basic", "K_psi", 9, 3)],
)
def test_condensed_solve_and_sign_equal_a_dense_factorisation(model_name, param, ntst, ncol):
    system, u, data, rng = _system_and_point(model_name, param, ntst, ncol, 0)
    assert system.numeric._condensation is not None
    signs = set()
    rows = [rng.standard_normal(u.size) for _ in range(3)]
    for row in [*rows, *(-r for r in rows)]:  # det is linear in the bordering row: both signs
        J = system.numeric.bordered_jacobian(u, data, row)
        lu = J.structured_lu({})
        assert isinstance(lu, condensation.CondensedLU)
        dense = J.toarray()
        b = rng.standard_normal(u.size)
        expected = np.linalg.solve(dense, b)
        np.testing.assert_allclose(lu.solve(b), expected, rtol=1e-8, atol=1e-9 * np.abs(expected).max())
        sign, log_abs = np.linalg.slogdet(dense)
        assert lu.sign() == sign == sparse.determinant_sign(J)
        assert sparse.log_determinant(J) == pytest.approx((sign, log_abs), rel=1e-10, abs=1e-10)
        solve, with_sign = sparse.factorize(J, with_sign=True)
        assert with_sign == sign
        np.testing.assert_allclose(solve(b), expected, rtol=1e-8, atol=1e-9 * np.abs(expected).max())
        signs.add(sign)
    two = np.column_stack([b, 2 * b])
    np.testing.assert_allclose(lu.solve(two)[:, 1], 2 * lu.solve(b), rtol=1e-12)
    assert signs == {-1.0, 1.0}


@needs_library
def test_a_singular_interval_falls_back_to_superlu():
    system, u, data, rng = _system_and_point("basic-freeplay", "K_theta", 8, 4, 1)
    numeric = system.numeric
    row = rng.standard_normal(u.size)
    J = numeric.bordered_jacobian(u, data, row)
    blocks, r_T, r_lam, dense = J.structured_lu.args
    broken = np.array(blocks)
    lay = system.layout
    n, m = lay.n_states, lay.ncol
    broken[:, n : n * m] = 0.0  # interval 0's interior columns (side by side, column-major)
    assert numeric._condensation.factorize(broken, r_T, r_lam, dense, {}) is None
    J.structured_lu = lambda options: None  # declined: factorize uses SuperLU on the whole
    b = rng.standard_normal(u.size)
    np.testing.assert_allclose(sparse.factorize(J)(b), np.linalg.solve(J.toarray(), b), rtol=1e-8, atol=1e-10)


def _reduced_matrix(N: int, n: int, red: np.ndarray, red_dense: np.ndarray) -> np.ndarray:
    """The reduced system as a dense matrix: block rows ``A_i x_i + B_i x_(i+1) + c_i [T, lambda]``,
    the periodicity ``x_0 - x_N`` and the dense rows."""
    R = n * (N + 1) + 2
    A = np.zeros((R, R))
    for i in range(N):
        A[i * n : (i + 1) * n, i * n : (i + 2) * n] = red[i, :, : 2 * n]
        A[i * n : (i + 1) * n, R - 2 :] = red[i, :, 2 * n :]
    A[N * n : N * n + n, :n] = np.eye(n)
    A[N * n : N * n + n, N * n : N * n + n] = -np.eye(n)
    A[N * n + n :] = red_dense
    return A


@needs_library
@pytest.mark.parametrize(("N", "n"), [(1, 2), (2, 1), (5, 3), (40, 4), (12, 18)])
def test_the_block_elimination_solves_the_reduced_system_with_its_determinant(N, n):
    rng = np.random.default_rng(N * 100 + n)
    red, red_dense = rng.standard_normal((N, n, 2 * n + 2)), rng.standard_normal((2, n * (N + 1) + 2))
    A = _reduced_matrix(N, n, red, red_dense)
    lu = condensation.BlockLU.factorize(N, n, 2, red, red_dense)
    b = rng.standard_normal(A.shape[0])
    expected = np.linalg.solve(A, b)
    np.testing.assert_allclose(lu.solve(b), expected, rtol=1e-9, atol=1e-10 * np.abs(expected).max())
    sign, log_abs = np.linalg.slogdet(A)
    assert (lu.sign(), lu.log_abs()) == pytest.approx((sign, log_abs), rel=1e-10)


@needs_library
def test_a_zero_pivot_of_the_block_elimination_is_declined():
    N, n = 4, 2
    rng = np.random.default_rng(3)
    red, red_dense = rng.standard_normal((N, n, 2 * n + 2)), rng.standard_normal((2, n * (N + 1) + 2))
    red[0, :, n : 2 * n] = red[1, :, :n] = 0.0  # x_1 only in the dense rows (two of its n columns)
    assert condensation.BlockLU.factorize(N, n, 2, red, red_dense) is None
