"""Orthogonal collocation of periodic orbits: the mesh, the unknowns' layout and the residual.

A periodic orbit ``y(t) = y(t + T)`` of ``y' = f(y, p)`` is sought in rescaled time
``tau = t / T`` on ``[0, 1]``. The mesh ``0 = tau_0 < ... < tau_N = 1`` (``N = NTST`` intervals of
widths ``h_i``) carries, in each interval, the polynomial of degree ``m = NCOL`` interpolating the
values ``y_{i,j}`` at the ``m + 1`` equally spaced nodes ``z_j = j / m`` (local coordinate
``z = (tau - tau_i) / h_i``); neighbouring intervals share their end nodes, so the profile has
``N m + 1`` nodes. With ``l_j`` the Lagrange basis on the nodes and ``c_k`` the ``m``
Gauss-Legendre points of ``(0, 1)`` (:func:`casadi.collocation_points`), the equations are

    collocation   sum_j l_j'(c_k) y_{i,j} - h_i T f( sum_j l_j(c_k) y_{i,j}, p ) = 0,  k = 1..m, all i
    periodicity   y_{0,0} - y_{N-1,m} = 0
    phase         sum_i sum_k b_k < sum_j l_j(c_k) y_{i,j},  sum_j l_j'(c_k) r_{i,j} > = 0

where ``b_k`` are the Gauss weights and ``r`` is a reference orbit on the same mesh: the phase
condition is the integral condition ``int_0^1 <y(tau), r'(tau)> dtau = 0`` (exact under Gauss
quadrature), which fixes the time shift by minimising the distance to ``r`` over shifts. There are
``n (N m + 1) + 1`` equations in the ``n (N m + 1) + 2`` unknowns ``u = [profile, T, lambda]`` with
``lambda`` the free parameter: one more unknown than equations, as continuation needs.

The residual is a CasADi SX Function ``(u, data) -> G`` whose ``data`` holds the mesh points, the
full parameter vector (the free parameter's slot is ignored) and the reference profile, so that
remeshing or moving the reference changes numbers, never the graph.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import casadi as ca
import numpy as np

from ...core import codegen
from ...model.ode import Model
from .mesh import Mesh
from .scheme import interval_function, interval_node_indices, scheme_of


@dataclass(frozen=True)
class OrbitLayout:
    """Names of the blocks of the unknowns ``u`` and of the residual's ``data`` vector.

    ``u = [profile (node-major: node 0 states, node 1 states, ...), T, lambda]``;
    ``data = [mesh points (N + 1), parameter vector, reference profile]``.
    Methods work on numpy arrays and CasADi columns alike.
    """

    n_states: int
    ntst: int
    ncol: int
    n_params: int

    @property
    def n_nodes(self) -> int:
        return self.ntst * self.ncol + 1

    @property
    def profile(self) -> slice:
        return slice(0, self.n_nodes * self.n_states)

    @property
    def period(self) -> int:
        return self.n_nodes * self.n_states

    @property
    def parameter(self) -> int:
        return self.period + 1

    @property
    def size(self) -> int:
        return self.parameter + 1

    @property
    def mesh_block(self) -> slice:
        return slice(0, self.ntst + 1)

    @property
    def params_block(self) -> slice:
        return slice(self.ntst + 1, self.ntst + 1 + self.n_params)

    @property
    def reference_block(self) -> slice:
        return slice(self.params_block.stop, self.params_block.stop + self.n_nodes * self.n_states)

    @property
    def data_size(self) -> int:
        return self.reference_block.stop

    def profile_of(self, u: np.ndarray) -> np.ndarray:
        """The profile of ``u`` as an ``(N m + 1, n)`` array."""
        return np.asarray(u)[self.profile].reshape(self.n_nodes, self.n_states)

    def pack(self, profile: np.ndarray, period: float, parameter: float) -> np.ndarray:
        return np.concatenate([np.asarray(profile, dtype=float).ravel(), [period, parameter]])

    def pack_data(self, mesh: Mesh, params: np.ndarray, reference: np.ndarray) -> np.ndarray:
        return np.concatenate([mesh.points, params, np.asarray(reference, dtype=float).ravel()])

    def nodes_matrix(self, column: ca.SX) -> ca.SX:
        """A profile column as the ``n x (N m + 1)`` SX matrix of node values (column ``q`` = node ``q``)."""
        return ca.reshape(column, self.n_states, self.n_nodes)


class LazySymbolic:
    """``residual`` and ``jacobian``: the SX pair a subclass's ``_build()`` returns, built on first use
    (seconds for a large system: numeric work goes through compiled kernels instead)."""

    @cached_property
    def _symbolic(self) -> tuple[ca.Function, ca.Function]:
        return self._build()

    residual = property(lambda self: self._symbolic[0])
    jacobian = property(lambda self: self._symbolic[1])


class CollocationSystem(LazySymbolic):
    """The collocation equations of ``model`` with ``param`` free, for a fixed ``NTST`` and ``NCOL``.

    Attributes:
        layout: the :class:`OrbitLayout` of ``u`` and ``data``.
        residual: Function ``(u, data) -> G`` (the equations of the module docstring), for symbolic
            use (IPOPT, derived defining systems); built on first use (seconds at ``N = 300``).
        jacobian: SX Function ``(u, data) -> G_u``, exact and sparse, built by blocks (linear cost),
            with ``residual``.
        numeric: the :class:`~flutter_casadi.periodic.collocation.assembly.CollocationAssembly` that evaluates
            ``G``, ``G_u`` and the interval Jacobians numerically (generated C when a compiler is
            present): what solvers use.
    """

    def __init__(self, model: Model, param: str, ntst: int, ncol: int = 4):
        self.model = model
        self.param = param
        self.param_slot = model.check_param(param)
        self.scheme = scheme_of(ncol)
        self.layout = OrbitLayout(model.n_states, ntst, ncol, len(model.params))
        self.interval = interval_function(model, ncol)

    def _build(self) -> tuple[ca.Function, ca.Function]:
        return self._residual_function()

    @cached_property
    def numeric(self):
        from .assembly import CollocationAssembly

        return CollocationAssembly(self)

    def defects(self, u: np.ndarray, data: np.ndarray) -> np.ndarray:
        """``h_i (y'(tau) - T f(y(tau), p))`` of the collocation polynomial at the nodes of every interval,
        ``(N, m + 1, n)``: zero at the Gauss points, and at the nodes of the order of the error that
        the interval adds to the orbit (also where the vector field has a corner the mesh misses)."""
        lay = self.layout
        n, m, N = lay.n_states, lay.ncol, lay.ntst
        p = np.array(data[lay.params_block], dtype=float)
        p[self.param_slot] = u[lay.parameter]
        blocks = lay.profile_of(u)[interval_node_indices(N, m)]  # (N, m + 1, n): Y_i column-major
        h = np.diff(data[lay.mesh_block])
        (out,) = defect_kernel(self.model, m)(blocks.reshape(-1), u[lay.period : lay.period + 1], h, p)
        return np.transpose(out.reshape(n, N, m + 1), (1, 2, 0))

    def phase_interval(self) -> ca.Function:
        """``(Y_i, R_i) -> sum_k b_k <y(c_k), r'(c_k)>``: one interval's share of the phase integral."""
        n, m = self.layout.n_states, self.layout.ncol
        Y, R = ca.SX.sym("Y", n, m + 1), ca.SX.sym("R", n, m + 1)
        y_gauss = ca.mtimes(Y, ca.DM(self.scheme.values.T))
        r_slope = ca.mtimes(R, ca.DM(self.scheme.derivatives.T))
        share = ca.mtimes(ca.sum1(y_gauss * r_slope), ca.DM(self.scheme.weights))
        return ca.Function("phase_interval", [Y, R], [share])

    def _split(self, u: ca.SX, data: ca.SX):
        lay = self.layout
        Y = lay.nodes_matrix(u[lay.profile])
        T, lam = u[lay.period], u[lay.parameter]
        mesh = data[lay.mesh_block]
        p = data[lay.params_block]
        p = ca.vertcat(*[lam if k == self.param_slot else p[k] for k in range(lay.n_params)])
        R = lay.nodes_matrix(data[lay.reference_block])
        return Y, T, mesh[1:] - mesh[:-1], p, R

    def interval_nodes(self, M: ca.SX) -> ca.SX:
        """``(n, N m + 1)`` node matrix -> ``(n, (m + 1) N)``: the interval node blocks side by side."""
        return M[:, [int(q) for q in interval_node_indices(self.layout.ntst, self.layout.ncol).ravel()]]

    def _residual_function(self) -> tuple[ca.Function, ca.Function]:
        """``(u, data) -> G`` as an MX Function around the SX equations, and their Jacobian built by blocks.

        ``G_u`` has dense columns (``T``, ``lambda`` enter every collocation equation) and a dense
        row (the phase condition); no one-sided colouring handles both, and CasADi's own Jacobian of
        the whole would cost ``O(size^2)``. The banded rows (reverse mode) and the phase row (one
        gradient) are differentiated apart and stacked, which is linear in the size; the MX wrapper
        (inlined into MX callers, so that they call the SX Function itself) keeps callers (the
        continuation engine, IPOPT) from expanding the SX graph and so from bypassing that Jacobian.
        """
        lay = self.layout
        u, data = ca.SX.sym("u", lay.size), ca.SX.sym("data", lay.data_size)
        Y, T, h, p, R = self._split(u, data)
        coll = self.interval.map(lay.ntst)(self.interval_nodes(Y), T, h.T, p)
        banded = ca.vertcat(ca.vec(coll), Y[:, 0] - Y[:, -1])
        phase = ca.sum2(self.phase_interval().map(lay.ntst)(self.interval_nodes(Y), self.interval_nodes(R)))
        G = ca.vertcat(banded, phase)
        blocks = [ca.vertcat(ca.jacobian(banded, x), ca.jacobian(phase, x)) for x in (u, data)]
        jac = ca.Function("jac_collocation_equations", [u, data, ca.SX.sym("G", G.numel())], blocks)
        equations = ca.Function(
            "collocation_equations", [u, data], [G], ["u", "data"], ["G"],
            {"custom_jacobian": jac, "jac_penalty": 0},
        )  # fmt: skip
        um, dm = ca.MX.sym("u", lay.size), ca.MX.sym("data", lay.data_size)
        jacobian = ca.Function("G_u", [u, data], [blocks[0]], ["u", "data"], ["G_u"])
        residual = ca.Function(
            "collocation", [um, dm], [equations(um, dm)], ["u", "data"], ["G"], {"always_inline": True}
        )
        return residual, jacobian

    def jacobian_blocks(self, u: np.ndarray, data: np.ndarray) -> np.ndarray:
        """The ``N`` interval Jacobians ``J_i = d(collocation equations of interval i) / d(y_{i,0..m})``,
        ``(N, n m, n (m + 1))`` with node-major columns: the blocks that Floquet condensation works on."""
        return self.numeric.interval_blocks(u, data)


def defect_kernel(model: Model, ncol: int) -> codegen.MappedKernel:
    """``(Y_i, T, h_i, p) -> h_i (y' - T f(y, p))`` at an interval's ``m + 1`` nodes (``n x (m + 1)``),
    mapped over the intervals (``T`` and ``p`` shared); one per model and ``NCOL``, every mesh size
    sharing it (and per state of :func:`~flutter_casadi.core.codegen.enabled`)."""
    return _defect_kernel(model, ncol, codegen.enabled())


@lru_cache(maxsize=16)
def _defect_kernel(model: Model, ncol: int, generated_c: bool) -> codegen.MappedKernel:
    n = model.n_states
    Y, T, h = ca.SX.sym("Y", n, ncol + 1), ca.SX.sym("T"), ca.SX.sym("h")
    p = ca.SX.sym("p", len(model.params))
    basis = scheme_of(ncol).basis
    z = np.linspace(0.0, 1.0, ncol + 1)
    slopes = ca.mtimes(Y, ca.DM(np.array([[lj.deriv()(x) for lj in basis] for x in z]).T))
    f = model.function.map(ncol + 1)(Y, p)  # the polynomial at its nodes is Y itself
    name = f"collocation_defect_{codegen.c_identifier(model.name)}_{ncol}"
    return codegen.MappedKernel(ca.Function(name, [Y, T, h, p], [slopes - h * T * f]), [1, 3])
