"""Numeric collocation: the residual, its sparse Jacobian and the interval blocks of periodic orbits
and of their bifurcations' defining systems, assembled in numpy from compiled interval kernels.

The collocation equations of :mod:`flutter_casadi.periodic.collocation.system` are, interval by interval,
``r_i(Y_i, T, h_i, p) = 0`` (``n m`` equations in the ``n (m + 1)`` node values ``Y_i``), plus the
periodicity rows ``y_0 - y_N`` and the phase row ``c . profile``, linear in the profile with
``c_{q,s} = sum_{i,k: q in i} b_k l_j(c_k) r'_{i,s}(c_k)`` (``q`` the ``j``-th node of interval
``i``, ``r`` the reference). So the whole of ``G`` and ``G_u`` follows from one small SX kernel of an
interval,

    (Y_i, T, h_i, p) -> (r_i, dr_i/dY_i, dr_i/dT, dr_i/dlambda),

mapped over the ``N`` intervals and generated as C (:func:`flutter_casadi.core.codegen.compiled`: one
library per model, free parameter and ``NCOL``, whatever the mesh), and from the phase
coefficients ``c``; the values are scattered into ``G_u``'s fixed CSC pattern. The residual stays
the one source of truth: the kernel *is* the residual's interval Function, differentiated by CasADi.
Building this costs milliseconds where CasADi's Jacobian of the whole residual costs seconds
(``O(N)`` with a large constant), and an evaluation about a millisecond at ``N = 300``.

The numeric defining systems of folds, flips and tori of cycles (LPC, PD, NS), from one compiled kernel.

The systems of :mod:`flutter_casadi.periodic.defining_systems` are, interval by interval, the
collocation rows ``r_i(Y_i, T, h_i, p)`` and the collocated variational rows

    s_i = dr_i/dY_i V_i + dr_i/dT v_T

of an eigenfunction ``V`` (LPC: ``w = (w_y, w_T)``; PD: ``v``, ``v_T = 0``; NS: ``a`` and ``b``,
each with ``v_T = 0``), plus rows linear in the unknowns but for ``theta`` (periodicity and phase of
the orbit, the eigenfunction's boundary condition, its normalisation). So ``H`` and ``H_u`` follow
from one small kernel

    (Y_i, T, h_i, p, V_i, v_T) -> (r_i, s_i and their derivatives in Y_i, T and the free parameters)

mapped over the intervals and generated as C (one library per model, free parameters and ``NCOL``;
their scales are applied outside; a kernel too large to compile quickly runs on CasADi's VM), and
the values are scattered into ``H_u``'s fixed
CSC pattern, as for ``G``. An evaluation costs about a
millisecond at ``N = 300`` where building the symbolic ``H_u`` costs seconds. The BPC system (it
holds ``G_x^T psi``) is not assembled here.
"""

from __future__ import annotations

import weakref
from functools import lru_cache, partial

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ...core import codegen
from ...core.evaluation import Evaluator
from ...core.scales import to_natural
from ...core.sparse import csc_template, with_pattern
from .condensation import IntervalStructure
from .scheme import interval_function, interval_node_indices

# the bordered Jacobian is factorised by condensation (.condensation) wherever the interval work is
# compiled (the Newton step row of `python -m benchmarks` times it); systems of up to DENSE_LIMIT
# unknowns are factorised dense before it is considered
KERNELS_KEPT = 16  # interval kernels remembered (models x parameters x NCOL)
PATTERNS_KEPT = 8  # collocation patterns remembered (mesh sizes: tens of MB each at 18 states)


def collocation_kernels(model, param_slot: int, ncol: int) -> tuple:
    """``(kernel, value_kernel, value_mapped, kernel_mapped)`` of the collocation intervals of ``model``
    with parameter ``param_slot`` free: ``kernel (Y_i, T, h_i, p) -> (r, r_Y, r_T, r_lambda)`` of the
    interval residual ``r`` (:func:`~.scheme.interval_function`), ``value_kernel`` its ``r`` alone,
    and both as :class:`~flutter_casadi.core.codegen.MappedKernel` over the intervals (``T`` and ``p``
    shared). One per model, parameter and ``NCOL``: every mesh size shares them (built, generated and
    compiled once, per state of :func:`~flutter_casadi.core.codegen.enabled`)."""
    return _collocation_kernels(model, param_slot, ncol, codegen.enabled())


@lru_cache(maxsize=KERNELS_KEPT)
def _collocation_kernels(model, param_slot: int, ncol: int, generated_c: bool) -> tuple:
    n = model.n_states
    Yv, T, h = ca.SX.sym("Y", n * (ncol + 1)), ca.SX.sym("T"), ca.SX.sym("h")
    p = ca.SX.sym("p", len(model.params))
    r = ca.vec(interval_function(model, ncol)(ca.reshape(Yv, n, ncol + 1), T, h, p))
    outputs = [r, ca.jacobian(r, Yv), ca.jacobian(r, T), ca.jacobian(r, p)[:, param_slot]]
    name = f"collocation_kernel_{codegen.c_identifier(model.name)}_{param_slot}_{ncol}"
    kernel = ca.Function(name, [Yv, T, h, p], [ca.densify(x) for x in outputs])
    value_kernel = ca.Function(f"{name}_value", [Yv, T, h, p], [r])
    # mapped over the intervals, T and p shared (what depends on them alone computed once a call)
    return (
        kernel,
        value_kernel,
        codegen.MappedKernel(value_kernel, [1, 3]),
        codegen.MappedKernel(kernel, [1, 3]),
    )


@lru_cache(maxsize=KERNELS_KEPT)
def parameter_kernel(model, slot: int, ncol: int, generated_c: bool) -> codegen.MappedKernel:
    """``(Y_i, T, h_i, p) -> dr_i/dp_slot``, mapped over the intervals (``T`` and ``p`` shared): the
    collocation residual's derivative in one more parameter (a fixed-period orbit's second)."""
    n = model.n_states
    Yv, T, h = ca.SX.sym("Y", n * (ncol + 1)), ca.SX.sym("T"), ca.SX.sym("h")
    p = ca.SX.sym("p", len(model.params))
    r = ca.vec(interval_function(model, ncol)(ca.reshape(Yv, n, ncol + 1), T, h, p))
    name = f"collocation_parameter_{codegen.c_identifier(model.name)}_{slot}_{ncol}"
    return codegen.MappedKernel(
        ca.Function(name, [Yv, T, h, p], [ca.densify(ca.jacobian(r, p)[:, slot])]), [1, 3]
    )


@lru_cache(maxsize=PATTERNS_KEPT)
def collocation_patterns(n: int, m: int, N: int, condensed: bool) -> tuple:
    """``(plain, bordered, structure)``: the CSC patterns of ``G_u`` and ``[G_u; row^T]`` (each
    ``(order, template)``, ``order`` taking the assembly's values into it) and the bordered matrix's
    :class:`~.condensation.IntervalStructure` (None unless ``condensed``); one per layout, shared by
    every model and problem of that size (they depend on ``n``, ``NCOL`` and ``NTST`` alone)."""
    rows, cols, P = n * m, n * (m + 1), n * (N * m + 1)
    block_rows = (np.arange(N)[:, None, None] * rows + np.arange(rows)[None, :, None]).repeat(cols, 2)
    block_cols = (np.arange(N)[:, None, None] * rows + np.arange(cols)[None, None, :]).repeat(rows, 1)
    coll, states, end = np.arange(N * rows), np.arange(n), N * rows
    r = np.concatenate([block_rows.ravel(), coll, coll, end + states, end + states, np.full(P, end + n)])
    T_lam = [np.full(N * rows, P), np.full(N * rows, P + 1)]
    c = np.concatenate([block_cols.ravel(), *T_lam, states, P - n + states, np.arange(P)])
    size = P + 2
    plain = csc_pattern(r, c, (size - 1, size))
    border = np.arange(size)  # [G_u; row^T]: the row's entries last in each column
    bordered = csc_pattern(
        np.concatenate([r, np.full(size, size - 1)]), np.concatenate([c, border]), (size, size)
    )
    return plain, bordered, IntervalStructure.of(bordered[1], [0], n, m, N) if condensed else None


class CollocationAssembly:
    """``G``, ``G_u`` and the interval Jacobians of a :class:`CollocationSystem` at numeric ``(u, data)``.

    ``residual(u, data) -> (G,)`` and ``jacobian(u, data) -> (G_u,)`` (scipy CSC, ``n x (n + 1)``)
    have the calling convention of :class:`~flutter_casadi.core.evaluation.Evaluator`, so that a
    :class:`~flutter_casadi.core.problem.ContinuationProblem` can use them in place of its Evaluators.
    ``kernel`` and ``value_kernel`` are the interval kernels (SX Functions), evaluated over the
    intervals by :class:`~flutter_casadi.core.codegen.MappedKernel`: generated C when ``compiled``,
    else (no compiler, ``FLUTTER_CASADI_CODEGEN=0``) CasADi's VM.
    """

    def __init__(self, system):  # a CollocationSystem
        lay = self.layout = system.layout
        # the system owns its assembly (system.numeric); a strong reference back would make a cycle that
        # keeps a system dropped from a cache, and its large patterns, alive until the cyclic collector runs
        self.system = weakref.proxy(system)
        n, m, N = lay.n_states, lay.ncol, lay.ntst
        self.rows, self.cols = n * m, n * (m + 1)
        self.intervals = interval_node_indices(N, m)
        self.kernel, self.value_kernel, self._value, self._full = collocation_kernels(
            system.model, system.param_slot, m
        )
        self.compiled = self._full.compiled
        self.shape = (lay.size - 1, lay.size)
        self._periodicity = np.concatenate([np.ones(n), -np.ones(n)])
        self._plain, self._bordered, self.condensed = collocation_patterns(n, m, N, self.compiled)
        self._phase: tuple[np.ndarray, np.ndarray] | None = None  # (reference, c) last computed
        self._last: tuple | None = None  # (u, data, kernel outputs) last evaluated

    def _arguments(self, u: np.ndarray, data: np.ndarray) -> tuple[np.ndarray, ...]:
        lay = self.layout
        profile = lay.profile_of(u)
        p = np.array(data[lay.params_block], dtype=float)
        p[self.system.param_slot] = u[lay.parameter]
        h = np.diff(data[lay.mesh_block])
        return profile[self.intervals].reshape(-1), np.array([u[lay.period]]), h, p

    def phase_coefficients(self, data: np.ndarray) -> np.ndarray:
        """``c`` with ``phase = c . profile`` (``(N m + 1, n)``): Gauss quadrature of ``<y, r'>``."""
        lay, scheme = self.layout, self.system.scheme
        reference = np.asarray(data[lay.reference_block], dtype=float).reshape(lay.n_nodes, lay.n_states)
        if self._phase is not None and np.array_equal(self._phase[0], reference):
            return self._phase[1]  # the reference changes once a step; G and G_u are called many times
        slopes = np.einsum("kj,ijs->iks", scheme.derivatives, reference[self.intervals])  # r'(c_k)
        shares = np.einsum("k,kj,iks->ijs", scheme.weights, scheme.values, slopes)
        c = np.zeros_like(reference)
        np.add.at(c, self.intervals, shares)
        self._phase = (reference.copy(), c)
        return c

    def residual(self, u: np.ndarray, data: np.ndarray) -> tuple[np.ndarray]:
        """``(G,)`` at ``(u, data)``: collocation, periodicity and phase rows."""
        profile = self.layout.profile_of(u)
        (r,) = self._value(*self._arguments(u, data))
        phase = np.sum(self.phase_coefficients(data) * profile)
        return (np.concatenate([r.ravel(order="F"), profile[0] - profile[-1], [phase]]),)

    def jacobian(self, u: np.ndarray, data: np.ndarray) -> tuple[sp.csc_matrix]:
        """``(G_u,)`` at ``(u, data)``: the exact sparse Jacobian on its fixed pattern."""
        order, template = self._plain
        return (with_pattern(template, self._values(u, data)[order]),)

    def bordered_jacobian(self, u: np.ndarray, data: np.ndarray, row: np.ndarray) -> sp.csc_matrix:
        """``[G_u; row^T]`` at ``(u, data)``, ``row`` dense, on its fixed pattern (no restacking).

        The matrix offers its condensed LU (:mod:`.condensation`) as ``structured_lu``, which
        :func:`~flutter_casadi.core.sparse.factorize` uses instead of SuperLU on the whole.
        """
        order, template = self._bordered
        matrix = with_pattern(template, np.concatenate([self._values(u, data), row])[order])
        if self.condensed is not None:
            matrix.structured_lu = partial(self.condensed.factorize, matrix.data)
        return matrix

    def parameter_column(self, u: np.ndarray, data: np.ndarray, slot: int) -> np.ndarray:
        """``dG/dp_slot`` on the collocation rows (interval by interval; the other rows hold no
        parameter)."""
        kernel = parameter_kernel(self.system.model, slot, self.layout.ncol, codegen.enabled())
        (column,) = kernel(*self._arguments(u, data))
        return column.ravel(order="F")

    def interval_blocks(self, u: np.ndarray, data: np.ndarray) -> np.ndarray:
        """The ``N`` interval Jacobians ``dr_i / dY_i`` as an array ``(N, n m, n (m + 1))``."""
        return self.interval_nodes(self._kernel_values(u, data)[1])

    def _kernel_values(self, u: np.ndarray, data: np.ndarray) -> tuple[np.ndarray, ...]:
        """The mapped kernel's outputs at ``(u, data)``; the last ones are kept (a point's Floquet
        blocks are the Jacobian's of its tangent)."""
        last = self._last
        if last is not None and np.array_equal(last[0], u) and np.array_equal(last[1], data):
            return last[2]
        outputs = self._full(*self._arguments(u, data))
        self._last = (np.array(u, dtype=float), np.array(data, dtype=float), outputs)
        return outputs

    def _values(self, u: np.ndarray, data: np.ndarray) -> np.ndarray:
        """The entries of ``G_u`` in the order of :meth:`_pattern` (before its permutation)."""
        _, blocks, r_T, r_lam = self._kernel_values(u, data)
        parts = [self.interval_nodes(blocks).ravel(), r_T.ravel(order="F"), r_lam.ravel(order="F")]
        return np.concatenate([*parts, self._periodicity, self.phase_coefficients(data).ravel()])

    def interval_nodes(self, side_by_side: np.ndarray) -> np.ndarray:
        return side_by_side.reshape(self.rows, self.layout.ntst, self.cols).transpose(1, 0, 2)


def csc_pattern(rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, sp.spmatrix]:
    """``(order, template)``: entries listed as ``(rows, cols)`` put in CSC order by ``order``, and
    the pattern as a template for :func:`~flutter_casadi.core.sparse.with_pattern`."""
    order = np.lexsort((rows, cols))
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=shape[1]))])
    return order, csc_template(rows[order], indptr, shape)


ASSEMBLED = ("LPC", "PD", "NS")
# kernels up to this size are compiled (basic-freeplay: 4.4k instructions, 2 s of cc); larger ones
# (gimballed-freeplay: 32k, over a minute of cc for a few evaluations per location) run on the VM
COMPILE_INSTRUCTIONS = 15_000


@lru_cache(maxsize=KERNELS_KEPT)
def cycle_kernel_function(model, slots: tuple[int, ...], ncol: int) -> ca.Function:
    """``(Y_i, T, h_i, p, V_i, v_T) -> (r, r_Y, r_T, r_q, s, s_Y, s_T, s_q)`` of one interval: its
    collocation residual ``r`` (:func:`~.scheme.interval_function`), ``s = r_Y V_i + r_T v_T`` (the
    variational rows of the LPC, PD and NS systems) and their derivatives, ``q`` the parameters in
    ``slots``. One per model, free parameters and ``NCOL``, whatever the mesh and the kind."""
    n = model.n_states
    Y, V = ca.SX.sym("Y", n * (ncol + 1)), ca.SX.sym("V", n * (ncol + 1))
    T, h, vT = ca.SX.sym("T"), ca.SX.sym("h"), ca.SX.sym("vT")
    p = ca.SX.sym("p", len(model.params))
    free = ca.vertcat(*[p[k] for k in slots])
    r = ca.vec(interval_function(model, ncol)(ca.reshape(Y, n, ncol + 1), T, h, p))
    s = ca.jtimes(r, ca.vertcat(Y, T), ca.vertcat(V, vT))  # forward mode: half the terms of r_Y V
    outputs = [r, ca.jacobian(r, Y), ca.jacobian(r, T), ca.jacobian(r, free)]
    outputs += [s, ca.jacobian(s, Y), ca.jacobian(s, T), ca.jacobian(s, free)]
    name = f"cycle_kernel_{codegen.c_identifier(model.name)}_{'_'.join(map(str, slots))}_{ncol}"
    return ca.Function(name, [Y, T, h, p, V, vT], [ca.densify(x) for x in outputs])


def cycle_kernel(model, slots: tuple[int, ...], ncol: int) -> codegen.MappedKernel | None:
    """:func:`cycle_kernel_function` as a :class:`~flutter_casadi.core.codegen.MappedKernel` over the
    intervals (``T``, ``p``, ``v_T`` shared), or None for a kernel too large to compile
    (:data:`COMPILE_INSTRUCTIONS`); one per state of :func:`~flutter_casadi.core.codegen.enabled`."""
    return _cycle_kernel(model, slots, ncol, codegen.enabled())


@lru_cache(maxsize=KERNELS_KEPT)
def _cycle_kernel(model, slots: tuple[int, ...], ncol: int, generated_c: bool) -> codegen.MappedKernel | None:
    kernel = cycle_kernel_function(model, slots, ncol)
    return (
        codegen.MappedKernel(kernel, [1, 3, 5]) if kernel.n_instructions() <= COMPILE_INSTRUCTIONS else None
    )


class CycleBifurcationAssembly:
    """``H(u, data)`` and ``H_u(u, data)`` (scipy CSC) of an LPC, PD or NS defining system.

    The unknowns, equations and data are those of the :class:`CycleBifurcationSystem` given (in the
    order of its symbolic ``residual``, which they equal to rounding).
    """

    def __init__(self, system):  # a CycleBifurcationSystem
        if system.kind not in ASSEMBLED:
            raise ValueError(f"no numeric assembly of the {system.kind} system")
        # the system owns its assembly (system.numeric); a strong reference back would make a cycle that
        # keeps a system dropped from a cache, and its large patterns, alive until the cyclic collector runs
        self.system = weakref.proxy(system)
        lay = system.layout
        self.layout = lay
        n, m, N = lay.n_states, lay.ncol, lay.ntst
        self.rows, self.cols = n * m, n * (m + 1)
        self.intervals = interval_node_indices(N, m)
        self.eigen = {"LPC": 1, "PD": 1, "NS": 2}[system.kind]  # variational blocks
        self.slots = [system.model.check_param(q) for q in system.free]
        self._kernel = cycle_kernel(system.model, tuple(self.slots), m)
        if self._kernel is None:
            kernel = cycle_kernel_function(system.model, tuple(self.slots), m)
            self._kernel = Evaluator(kernel.map(f"{kernel.name()}_map", "serial", N, [1, 3, 5], []))
        self.shape = (system.n_equations, system.n_unknowns)
        self._pattern()
        # the orbit's profile and each eigenfunction's (one per variational block) on the mesh
        self._profiles = [0, *(system.aux.start + e * lay.period for e in range(self.eigen))]
        self.condensed = IntervalStructure.of(self._csc[1], self._profiles, n, m, N)
        self._bordered: tuple | None = None  # built on first use (curves)

    # --- the fixed pattern --------------------------------------------------------------------
    def _pattern(self) -> None:
        """Row and column indices of every entry of ``H_u``, in the order :meth:`_values` lists them."""
        lay, sysm = self.layout, self.system
        n, N, P, nm = lay.n_states, lay.ntst, lay.period, self.rows
        A, mf = sysm.aux.start, sysm.n_free
        ycols = (self.intervals[:, :, None] * n + np.arange(n)).reshape(N, self.cols)  # (N, cols)
        block_rows = np.arange(N)[:, None, None] * nm + np.arange(nm)[None, :, None]
        states = np.arange(n)

        def block(row0: int, col0: int):  # interval Jacobian blocks (N, nm, cols)
            return (row0 + block_rows).repeat(self.cols, 2).ravel(), np.broadcast_to(
                col0 + ycols[:, None, :], (N, nm, self.cols)
            ).ravel()

        def column(row0: int, c: int):  # one value per collocation row, all in column c
            return row0 + np.arange(N * nm), np.full(N * nm, c)

        def dense(row: int, col0: int, size: int):
            return np.full(size, row), col0 + np.arange(size)

        parts = [block(0, 0), column(0, P)] + [column(0, P + 1 + k) for k in range(mf)]
        parts += [(N * nm + states, states), (N * nm + states, P - n + states)]
        for e in range(self.eigen):
            row0 = P + e * N * nm
            parts += [block(row0, 0), column(row0, P)] + [column(row0, P + 1 + k) for k in range(mf)]
            parts.append(block(row0, A + e * P))
            if sysm.kind == "LPC":
                parts.append(column(row0, A + P))
        rb = P + self.eigen * N * nm  # the eigenfunction's boundary rows
        if sysm.kind in ("LPC", "PD"):
            parts += [(rb + states, A + states), (rb + states, A + P - n + states)]
        else:
            b0, theta = A + P, A + 2 * P
            for k, (end, first, second) in enumerate([(A, A, b0), (b0, A, b0)]):
                rows = rb + k * n + states
                parts += [(rows, end + P - n + states), (rows, first + states), (rows, second + states)]
                parts.append((rows, np.full(n, theta)))
        rd = rb + self.eigen * n  # the dense rows: phase, then the normalisations
        parts.append(dense(rd, 0, P))
        if sysm.kind == "LPC":
            parts += [dense(rd + 1, A, P), dense(rd + 2, A, P + 1)]
        elif sysm.kind == "PD":
            parts.append(dense(rd + 1, A, P))
        else:
            parts += [dense(rd + 1, A, 2 * P), dense(rd + 2, A, 2 * P)]
        rows, cols = (np.concatenate([np.asarray(p[i]) for p in parts]) for i in (0, 1))
        self._csc = csc_pattern(rows, cols, self.shape)
        self._entries = (rows.astype(np.int32), cols.astype(np.int32))  # for the bordered pattern

    # --- evaluation -----------------------------------------------------------------------------
    def _arguments(self, u: np.ndarray, data: np.ndarray):
        """Interval node values, ``T``, widths, natural parameters and ``dp/dq`` of the free ones."""
        lay, sysm = self.layout, self.system
        p = np.array(data[lay.params_block], dtype=float)
        q = u[lay.parameter : lay.parameter + sysm.n_free]
        for slot, value, scale in zip(self.slots, q, sysm.scales, strict=True):
            p[slot] = to_natural(value, scale)
        scales = zip(self.slots, sysm.scales, strict=True)
        dp_dq = np.array([p[s] * np.log(10.0) if sc == "log" else 1.0 for s, sc in scales])
        return self._nodes(u[: lay.period]), u[lay.period], np.diff(data[lay.mesh_block]), p, dp_dq

    def _nodes(self, profile: np.ndarray) -> np.ndarray:
        return np.asarray(profile).reshape(self.layout.n_nodes, self.layout.n_states)[self.intervals].ravel()

    def _eigenfunctions(self, u: np.ndarray) -> list[tuple[np.ndarray, float]]:
        """``(V, v_T)`` of each variational block."""
        P, aux = self.layout.period, u[self.system.aux]
        if self.system.kind == "LPC":
            return [(aux[:P], float(aux[P]))]
        return [(aux[e * P : (e + 1) * P], 0.0) for e in range(self.eigen)]

    def _evaluate(self, u: np.ndarray, data: np.ndarray):
        Y, T, h, p, dp_dq = self._arguments(u, data)
        out = [self._kernel(Y, [T], h, p, self._nodes(V), [vT]) for V, vT in self._eigenfunctions(u)]
        return out, dp_dq

    def _phase(self, data: np.ndarray) -> np.ndarray:
        return self.system.collocation.numeric.phase_coefficients(data[: self.layout.data_size]).ravel()

    def residual(self, u: np.ndarray, data: np.ndarray) -> np.ndarray:
        """``H`` at ``(u, data)``."""
        lay, sysm = self.layout, self.system
        n, P = lay.n_states, lay.period
        out, _ = self._evaluate(u, data)
        y, aux, ref = u[:P], u[sysm.aux], data[lay.data_size :]
        c = self._phase(data)
        parts = [out[0][0].ravel(order="F"), y[:n] - y[P - n :]]
        parts += [o[4].ravel(order="F") for o in out]
        if sysm.kind == "LPC":
            parts += [aux[:n] - aux[P - n : P], [c @ y, c @ aux[:P], ref @ aux - 1.0]]
        elif sysm.kind == "PD":
            parts += [aux[:n] + aux[P - n :], [c @ y, ref @ aux - 1.0]]
        else:
            a, b, theta = aux[:P], aux[P : 2 * P], aux[-1]
            cs, sn = np.cos(theta), np.sin(theta)
            a0, b0 = ref[:P], ref[P:]
            parts += [
                a[P - n :] - cs * a[:n] + sn * b[:n],
                b[P - n :] - sn * a[:n] - cs * b[:n],
                [c @ y, a0 @ a + b0 @ b - 1.0, a0 @ b - b0 @ a],
            ]
        return np.concatenate(parts)

    def jacobian(self, u: np.ndarray, data: np.ndarray) -> sp.csc_matrix:
        """``H_u`` at ``(u, data)``: exact and sparse, on its fixed pattern; a square one offers its
        condensed LU (:mod:`.condensation`) as ``structured_lu``."""
        order, template = self._csc
        matrix = with_pattern(template, self._values(u, data)[order])
        if self.condensed is not None:
            matrix.structured_lu = partial(self.condensed.factorize, matrix.data)
        return matrix

    def bordered_jacobian(self, u: np.ndarray, data: np.ndarray, row: np.ndarray) -> sp.csc_matrix:
        """``[H_u; row^T]`` (a curve's system, one unknown more than equations, bordered by the engine)
        on its fixed pattern, offering its condensed LU as ``structured_lu``."""
        if self._bordered is None:
            rows, cols = self._entries
            size = self.shape[1]
            self._bordered = csc_pattern(
                np.concatenate([rows, np.full(size, self.shape[0])]), np.concatenate([cols, np.arange(size)]),
                (size, size),
            )  # fmt: skip
            lay = self.layout
            structure = IntervalStructure.of(
                self._bordered[1], self._profiles, lay.n_states, lay.ncol, lay.ntst
            )
            self._bordered = (*self._bordered, structure)
        order, template, structure = self._bordered
        matrix = with_pattern(template, np.concatenate([self._values(u, data), row])[order])
        if structure is not None:
            matrix.structured_lu = partial(structure.factorize, matrix.data)
        return matrix

    def _values(self, u: np.ndarray, data: np.ndarray) -> np.ndarray:
        """The entries of ``H_u`` in the order of :meth:`_pattern`."""
        lay, sysm = self.layout, self.system
        n, N, P = lay.n_states, lay.ntst, lay.period
        out, dp_dq = self._evaluate(u, data)

        def blocks(side_by_side: np.ndarray, width: int) -> np.ndarray:  # (nm, width N) -> (N, nm, width)
            return side_by_side.reshape(self.rows, N, width).transpose(1, 0, 2)

        def orbit_columns(Y_part, T_part, p_part) -> list[np.ndarray]:
            p_blocks = blocks(p_part, len(self.slots))
            free = [p_blocks[:, :, k].ravel() * d for k, d in enumerate(dp_dq)]
            return [blocks(Y_part, self.cols).ravel(), T_part.ravel(order="F"), *free]

        _, r_Y, r_T, r_p = out[0][:4]
        values = orbit_columns(r_Y, r_T, r_p) + [np.ones(n), -np.ones(n)]
        r_Y_blocks = blocks(r_Y, self.cols).ravel()
        for o in out:
            values += orbit_columns(o[5], o[6], o[7])
            values.append(r_Y_blocks)
            if sysm.kind == "LPC":
                values.append(r_T.ravel(order="F"))
        aux, ref, c = u[sysm.aux], data[lay.data_size :], self._phase(data)
        if sysm.kind == "LPC":
            values += [np.ones(n), -np.ones(n), c, c, ref]
        elif sysm.kind == "PD":
            values += [np.ones(n), np.ones(n), c, ref]
        else:
            a, b, theta = aux[:P], aux[P : 2 * P], aux[-1]
            cs, sn = np.cos(theta), np.sin(theta)
            a0, b0 = ref[:P], ref[P:]
            values += [np.ones(n), np.full(n, -cs), np.full(n, sn), sn * a[:n] + cs * b[:n]]
            values += [np.ones(n), np.full(n, -sn), np.full(n, -cs), -cs * a[:n] + sn * b[:n]]
            values += [c, np.concatenate([a0, b0]), np.concatenate([-b0, a0])]
        return np.concatenate(values)
