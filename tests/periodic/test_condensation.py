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


def assert_solves_as_dense(solve, dense: np.ndarray, rng, rtol: float = 1e-8) -> np.ndarray:
    """``solve(b)`` for a random ``b`` equals the dense solution (``atol`` a tenth of ``rtol`` times
    its largest entry); returns ``b``."""
    b = rng.standard_normal(dense.shape[0])
    expected = np.linalg.solve(dense, b)
    np.testing.assert_allclose(solve(b), expected, rtol=rtol, atol=0.1 * rtol * np.abs(expected).max())
    return b


@needs_library
@pytest.mark.parametrize(
    ("model_name", "param", "ntst", "ncol"),
    [("basic-freeplay", "K_theta", 12, 4), ("basic-freeplay", "K_theta", 7, 2), ("basic", "K_psi", 9, 3)],
)
def test_condensed_solve_and_sign_equal_a_dense_factorisation(model_name, param, ntst, ncol):
    system, u, data, rng = _system_and_point(model_name, param, ntst, ncol, 0)
    assert system.numeric.condensed is not None
    signs = set()
    rows = [rng.standard_normal(u.size) for _ in range(3)]
    for row in [*rows, *(-r for r in rows)]:  # det is linear in the bordering row: both signs
        J = system.numeric.bordered_jacobian(u, data, row)
        lu = J.structured_lu({})
        assert isinstance(lu, condensation.CondensedLU)
        dense = J.toarray()
        b = assert_solves_as_dense(lu.solve, dense, rng)
        sign, log_abs = np.linalg.slogdet(dense)
        assert lu.sign() == sign == sparse.determinant_sign(J)
        assert sparse.log_determinant(J) == pytest.approx((sign, log_abs), rel=1e-10, abs=1e-10)
        solve, with_sign = sparse.factorize(J, with_sign=True)
        assert with_sign == sign
        assert_solves_as_dense(solve, dense, rng)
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
    n, m = system.layout.n_states, system.layout.ncol
    broken = J.data.copy()
    columns = np.repeat(np.arange(J.shape[1]), np.diff(J.indptr))
    broken[(columns >= n) & (columns < n * m)] = 0.0  # interval 0's interior columns
    assert numeric.condensed.factorize(broken, {}) is None
    J.structured_lu = lambda options: None  # declined: factorize uses SuperLU on the whole
    b = rng.standard_normal(u.size)
    np.testing.assert_allclose(sparse.factorize(J)(b), np.linalg.solve(J.toarray(), b), rtol=1e-8, atol=1e-10)


@needs_library
@pytest.mark.parametrize(
    ("N", "nb", "ns"), [(1, 2, 2), (2, 1, 2), (5, 3, 3), (40, 4, 2), (12, 18, 2), (7, 6, 4)]
)
def test_the_block_elimination_solves_the_reduced_system_with_its_determinant(N, nb, ns):
    """Block rows ``A_i x_i + B_i x_(i+1) + C_i s``, boundary rows in ``[x_0, x_N, s]`` and dense rows:
    the solution, sign and log-modulus of the determinant of a dense factorisation."""
    rng = np.random.default_rng(N * 100 + nb)
    R = (N + 1) * nb + ns
    red, boundary = rng.standard_normal((N, nb, 2 * nb + ns)), rng.standard_normal((nb, 2 * nb + ns))
    dense = rng.standard_normal((ns, R))
    A = condensation.reduced_matrix(N, nb, ns, red, boundary, dense).toarray()
    assert (
        A[N * nb, 0] == boundary[0, 0] and A[N * nb, N * nb] == boundary[0, nb] and A[0, nb] == red[0, 0, nb]
    )
    lu = condensation.BlockLU.factorize(N, nb, ns, red, boundary, dense)
    assert_solves_as_dense(lu.solve, A, rng, rtol=1e-9)
    sign, log_abs = np.linalg.slogdet(A)
    assert (lu.sign(), lu.log_abs()) == pytest.approx((sign, log_abs), rel=1e-10)


@needs_library
def test_a_zero_pivot_of_the_block_elimination_is_declined():
    N, nb, ns = 4, 2, 2
    rng = np.random.default_rng(3)
    red, boundary = rng.standard_normal((N, nb, 2 * nb + ns)), rng.standard_normal((nb, 2 * nb + ns))
    dense = rng.standard_normal((ns, (N + 1) * nb + ns))
    red[0, :, nb : 2 * nb] = red[1, :, :nb] = 0.0  # x_1 only in the dense rows
    assert condensation.BlockLU.factorize(N, nb, ns, red, boundary, dense) is None


@needs_library
@pytest.mark.parametrize("kind", ["LPC", "PD", "NS"])
def test_the_defining_systems_are_condensed_to_a_dense_factorisations_solution(kind):
    """The square LPC, PD and NS systems (two profiles, three for NS, and their scalars): the condensed
    LU solves them with the sign and log-modulus of the determinant of a dense factorisation."""
    from flutter_casadi.periodic.defining_systems import CycleBifurcationSystem

    model = load_model("basic-freeplay")
    system = CycleBifurcationSystem(model, kind, ("K_theta",), ("linear",), 6, 4)
    assert system.numeric.condensed is not None
    mesh = Mesh.uniform(6, 4)
    rng = np.random.default_rng(7)
    phase = 2 * np.pi * mesh.nodes[:, None] * np.arange(1, 5)[None, :]
    profile = 1e-2 * np.cos(phase) + 1e-3 * rng.standard_normal((mesh.n_nodes, 4))
    u = np.concatenate([profile.ravel(), [0.4, 0.15], rng.standard_normal(system.aux_size)])
    data = system.collocation.layout.pack_data(mesh, model.parameter_vector(), profile)
    J = system.H_u(u, np.concatenate([data, rng.standard_normal(system.reference_size)]))
    lu = J.structured_lu({})
    dense = J.toarray()
    assert_solves_as_dense(lu.solve, dense, rng)
    sign, log_abs = np.linalg.slogdet(dense)
    assert (lu.sign(), lu.log_abs()) == pytest.approx((sign, log_abs), rel=1e-9)


@needs_library
def test_a_curves_bordered_system_is_condensed_to_a_dense_factorisations_solution():
    """The LPC system in two free parameters, bordered by a row as the engine borders it: the same
    matrix as ``[H_u; row^T]`` stacked, solved by condensation as a dense factorisation solves it."""
    from flutter_casadi.periodic.defining_systems import CycleBifurcationSystem

    model = load_model("basic-freeplay")
    system = CycleBifurcationSystem(model, "LPC", ("K_theta", "K_psi"), ("linear", "linear"), 5, 3)
    assert system.numeric.condensed is None  # not square
    mesh = Mesh.uniform(5, 3)
    rng = np.random.default_rng(8)
    profile = 1e-2 * np.cos(2 * np.pi * mesh.nodes[:, None] * np.arange(1, 5)[None, :])
    u = np.concatenate([profile.ravel(), [0.4, 0.15, 0.3], rng.standard_normal(system.aux_size)])
    data = np.concatenate(
        [system.collocation.layout.pack_data(mesh, model.parameter_vector(), profile),
         rng.standard_normal(system.reference_size)]
    )  # fmt: skip
    row = rng.standard_normal(u.size)
    J = system.numeric.bordered_jacobian(u, data, row)
    stacked = sparse.with_row(system.H_u(u, data), row).toarray()
    np.testing.assert_array_equal(J.toarray(), stacked)
    assert_solves_as_dense(J.structured_lu({}).solve, stacked, rng)
