"""Defining systems of the bifurcations of periodic orbits on the collocation discretisation.

``G(y, T; p) = 0`` are the collocation rows ``F``, the periodicity ``y(0) - y(1)`` and the integral
phase condition of :mod:`flutter_casadi.periodic.collocation.system` (profile ``y``, period ``T``).
``F_y v``, the collocation of the variational equation ``v' = T f_y(y(tau), p) v``, is a directional
derivative (``jtimes``), so every system stays banded. Each system adds to the orbit an
eigenfunction of its critical multiplier (the standard extended systems AUTO-07p continues):

    LPC  w = (w_y, w_T):   G_(y,T) w = 0,                                <w0, w> - 1 = 0
    PD   v:                F_y v = 0,   v(0) + v(1) = 0,                 <v0, v> - 1 = 0
    NS   (a, b, theta):    F_y a = 0,   F_y b = 0,
                           a(1) - cos(theta) a(0) + sin(theta) b(0) = 0,
                           b(1) - sin(theta) a(0) - cos(theta) b(0) = 0,
                           <a0, a> + <b0, b> - 1 = 0,   <a0, b> - <b0, a> = 0
    BPC  (psi, beta):      G + beta psi = 0,   G_x^T psi = 0,   psi . psi - 1 = 0

LPC: ``G_(y,T)`` is singular (the family turns, 1 is a double multiplier); PD: a multiplier -1
(``v(1) = -v(0)``); NS: the pair ``exp(+-i theta)`` (``v = a + i b``, ``v(1) = e^(i theta) v(0)``,
``k = cos theta``); BPC: ``G_x``, ``x = (y, T, lambda)``, loses rank, ``psi`` spanning its left
kernel (the slack ``beta`` vanishes at a solution). The references ``w0``, ``v0``, ``(a0, b0)`` are
the previous eigenfunction scaled to satisfy the normalisation; they follow the collocation data.

The unknowns are ``u = [y, T, q, aux]`` with the free parameters ``q = (q1, .., qm)`` on their
scales, ``q1`` the orbit family's own. ``m = 1``: a square system whose root is the special point
(:meth:`CycleBifurcationSystem.locate`, Newton from a detection); ``m = 2``: one unknown more than
equations, the two-parameter curve of :mod:`flutter_casadi.periodic.curves`. The Jacobian is
built by blocks, banded rows apart from the few dense ones, as in
:class:`~flutter_casadi.periodic.collocation.system.CollocationSystem`.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property, lru_cache

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..core.evaluation import Evaluator
from ..core.newton import newton
from ..core.scales import natural_expression, to_natural
from ..core.sparse import solve_sparse, unit
from ..errors import ConvergenceError, InputError
from ..model.ode import Model
from .collocation.assembly import ASSEMBLED, CycleBifurcationAssembly
from .collocation.floquet import floquet_multipliers
from .collocation.mesh import Mesh
from .collocation.system import CollocationSystem, LazySymbolic

KINDS = ("LPC", "PD", "NS", "BPC")
NEWTON_TOL = 1e-10
SYSTEMS_KEPT = 8  # defining systems shared between problems (the most recently used)
LOCATE_ITERATIONS = 12  # from a detection Newton converges in 5 to 7; more is a start that fails
# from a location interpolated onto a finer mesh (its error estimate) Newton can creep on the stiff
# freeplay orbits: figure 14's fold at K_psi = 0.18 needs 13 to 40 there, and is 2.7e-5 off without
REFINED_ITERATIONS = 40
# The BPC system holds G_x^T psi beside G: minimum degree on A^T + A fills it badly (gimballed, NTST 80:
# 19.6 s an LU against COLAMD's 1.7 s); the LPC/PD/NS systems keep the default (0.10 s against 0.39 s)
LU_OPTIONS = {"BPC": {"permc_spec": "COLAMD"}}


@lru_cache(maxsize=SYSTEMS_KEPT)
def defining_system(
    model: Model, kind: str, free: tuple[str, ...], scales: tuple[str, ...], ntst: int, ncol: int
) -> CycleBifurcationSystem:
    """The :class:`CycleBifurcationSystem` of these arguments, shared by every family and curve that
    needs it (a BPC system's symbolic Jacobian takes seconds to build at a few hundred intervals)."""
    return CycleBifurcationSystem(model, kind, list(free), list(scales), ntst, ncol)


class CycleBifurcationSystem(LazySymbolic):
    """The defining system of ``kind`` for ``model`` with ``free`` parameters (on ``scales``) on an
    ``ntst`` x ``ncol`` collocation mesh; the other parameters come from the data.

    Attributes:
        collocation: the one-parameter :class:`CollocationSystem` in ``free[0]``.
        residual, jacobian: SX Functions ``(u, data) -> H`` and ``-> H_u`` (sparse, exact), built
            on first use; :meth:`H` and :meth:`H_u` evaluate them through :attr:`numeric` instead.
        aux: the slice of ``u`` holding the eigenfunction (and ``theta``, ``beta``).
    """

    def __init__(
        self,
        model: Model,
        kind: str,
        free: Sequence[str],
        scales: Sequence[str],
        ntst: int,
        ncol: int,
    ):
        if kind not in KINDS:
            raise InputError(f"no defining system for {kind!r} (known: {', '.join(KINDS)})")
        if kind == "BPC" and len(free) != 1:
            raise InputError("the branch point of cycles is located with one free parameter only")
        self.model, self.kind, self.free, self.scales = model, kind, list(free), list(scales)
        self.collocation = CollocationSystem(model, free[0], ntst, ncol)
        lay = self.layout = self.collocation.layout
        self.n_free = len(free)
        self.profile_size = lay.period
        start = lay.parameter + self.n_free
        self.aux_size = {
            "LPC": lay.period + 1,
            "PD": lay.period,
            "NS": 2 * lay.period + 1,
            "BPC": lay.size,  # psi (one per equation of G) and beta
        }[kind]
        self.aux = slice(start, start + self.aux_size)
        self.reference_size = {"LPC": lay.period + 1, "PD": lay.period, "NS": 2 * lay.period, "BPC": 0}[kind]
        self.n_unknowns = self.aux.stop
        self.n_equations = self.n_unknowns - (self.n_free - 1)  # square with one free parameter

    @cached_property
    def numeric(self) -> CycleBifurcationAssembly | None:
        """The numeric assembly of ``H`` and ``H_u`` (generated C), None for BPC (symbolic)."""
        return CycleBifurcationAssembly(self) if self.kind in ASSEMBLED else None

    # --- the equations ---------------------------------------------------------------------------
    def _build(self) -> tuple[ca.Function, ca.Function]:
        lay, col, m = self.layout, self.collocation, self.n_free
        y, T, q = ca.SX.sym("y", lay.period), ca.SX.sym("T"), ca.SX.sym("q", m)
        aux = ca.SX.sym("aux", self.aux_size)
        data = ca.SX.sym("data", lay.data_size + self.reference_size)
        mesh, p, R = data[lay.mesh_block], data[lay.params_block], data[lay.reference_block]
        ref = data[lay.data_size :]
        slots = {self.model.check_param(name): i for i, name in enumerate(self.free)}
        p = ca.vertcat(
            *[natural_expression(q[slots[k]], self.scales[slots[k]]) if k in slots else p[k]
              for k in range(lay.n_params)]
        )  # fmt: skip
        Y = lay.nodes_matrix(y)
        coll = ca.vec(col.interval.map(lay.ntst)(col.interval_nodes(Y), T, (mesh[1:] - mesh[:-1]).T, p))
        periodic = Y[:, 0] - Y[:, -1]
        share = col.phase_interval().map(lay.ntst)
        phase = ca.sum2(share(col.interval_nodes(Y), col.interval_nodes(lay.nodes_matrix(R))))
        banded, dense = [coll, periodic], [phase]
        n_p = lay.period
        if self.kind == "LPC":
            z = ca.vertcat(y, T)
            banded.append(ca.jtimes(ca.vertcat(coll, periodic), z, aux))
            dense += [ca.jtimes(phase, z, aux), ca.dot(ref, aux) - 1]
        elif self.kind == "PD":
            V = lay.nodes_matrix(aux)
            banded += [ca.jtimes(coll, y, aux), V[:, 0] + V[:, -1]]
            dense.append(ca.dot(ref, aux) - 1)
        elif self.kind == "NS":
            a, b, theta = aux[:n_p], aux[n_p : 2 * n_p], aux[-1]
            A, B = lay.nodes_matrix(a), lay.nodes_matrix(b)
            c, s = ca.cos(theta), ca.sin(theta)
            banded += [
                ca.jtimes(coll, y, a),
                ca.jtimes(coll, y, b),
                A[:, -1] - c * A[:, 0] + s * B[:, 0],
                B[:, -1] - s * A[:, 0] - c * B[:, 0],
            ]
            a0, b0 = ref[:n_p], ref[n_p:]
            dense += [ca.dot(a0, a) + ca.dot(b0, b) - 1, ca.dot(a0, b) - ca.dot(b0, a)]
        else:  # BPC
            psi, beta = aux[:-1], aux[-1]
            x = ca.vertcat(y, T, q)
            G = ca.vertcat(coll, periodic, phase)
            Gt_psi = ca.jtimes(G, x, psi, True)
            nb = coll.numel() + periodic.numel()
            banded = [ca.vertcat(coll, periodic) + beta * psi[:nb], Gt_psi[: lay.period]]
            dense = [phase + beta * psi[nb], Gt_psi[lay.period :], ca.dot(psi, psi) - 1]
        u = ca.vertcat(y, T, q, aux)
        rows_b, rows_d = ca.vertcat(*banded), ca.vertcat(*dense)
        residual = ca.Function(f"G_{self.kind}", [u, data], [ca.vertcat(rows_b, rows_d)])
        J = ca.vertcat(ca.jacobian(rows_b, u), ca.jacobian(rows_d, u))
        return residual, ca.Function(f"G_{self.kind}_u", [u, data], [J])

    @cached_property
    def _evaluators(self) -> tuple[Evaluator, Evaluator]:
        return Evaluator(self.residual), Evaluator(self.jacobian)

    def H(self, u: np.ndarray, data: np.ndarray) -> np.ndarray:
        if self.numeric is not None:
            return self.numeric.residual(u, data)
        return self._evaluators[0](u, data)[0]

    def H_u(self, u: np.ndarray, data: np.ndarray) -> sp.csc_matrix:
        if self.numeric is not None:
            return self.numeric.jacobian(u, data)
        J = self._evaluators[1](u, data)[0]
        return J if sp.issparse(J) else sp.csc_matrix(J)

    # --- eigenfunctions and their references -----------------------------------------------------
    def references(self, aux: np.ndarray) -> np.ndarray:
        """The normalisation data for the eigenfunction in ``aux`` (it satisfies them itself)."""
        n_p = self.profile_size
        if self.kind in ("LPC", "PD"):
            return aux / np.dot(aux, aux)
        if self.kind == "NS":
            ab = aux[: 2 * n_p]
            return ab / np.dot(ab, ab)
        return np.zeros(0)

    def profile_blocks(self, offset: int = 0) -> list[slice]:
        """Slices of ``u`` (shifted by ``offset``) holding profiles: the orbit's and the eigenfunctions'."""
        n_p, start = self.profile_size, self.aux.start
        blocks = [slice(0, n_p)]
        if self.kind in ("LPC", "PD"):
            blocks.append(slice(start, start + n_p))
        elif self.kind == "NS":
            blocks += [slice(start, start + n_p), slice(start + n_p, start + 2 * n_p)]
        return [slice(b.start + offset, b.stop + offset) for b in blocks]

    def initial_aux(self, x: np.ndarray, data: np.ndarray) -> np.ndarray:
        """The eigenfunction guess at the orbit ``x = [y, T, q1]`` (``data``: its collocation data).

        LPC: the ``(y, T)`` part of the kernel of ``G_x``; PD and NS: inverse iteration for the
        Floquet eigenfunction of the multiplier -1, or of the complex multiplier nearest the unit
        circle (``theta`` its angle in ``(0, pi)``); BPC: the left null vector of ``[G_x; t^T]``.
        Raises :class:`ConvergenceError` for NS without a complex multiplier (a neutral saddle).
        ``x``'s parameter is on the system's scale; the orbit's collocation is evaluated at its natural
        value (on a log scale ``q = log10 p``, not ``p = q``).
        """
        lay = self.layout
        x = x.copy()
        x[lay.parameter] = to_natural(float(x[lay.parameter]), self.scales[0])
        J = self.collocation.numeric.jacobian(x, data)[0]
        rng = np.random.default_rng(0)
        if self.kind == "LPC":
            row = rng.uniform(0.5, 1.5, lay.size)
            w = solve_sparse(sp.vstack([J, row[None, :]], format="csc"), unit(lay.size, -1))
            return w[:-1] / np.linalg.norm(w[:-1])
        if self.kind == "PD":
            return floquet_eigenfunction(J, lay.n_states, lay.ncol, lay.ntst, -1.0).real
        if self.kind == "NS":
            mu = floquet_multipliers(self.collocation.jacobian_blocks(x, data), lay.n_states)
            pairs = mu[mu.imag > 1e-8 * (1 + np.abs(mu))]
            if not pairs.size:
                raise ConvergenceError("no complex pair of multipliers (a neutral saddle, not a torus)")
            mu_c = pairs[np.argmin(np.abs(np.abs(pairs) - 1.0))]
            v = floquet_eigenfunction(J, lay.n_states, lay.ncol, lay.ntst, mu_c)
            return np.concatenate([v.real, v.imag, [np.angle(mu_c)]])
        row = rng.uniform(0.5, 1.5, lay.size)
        M = sp.vstack([J, row[None, :]], format="csc").T.tocsc()
        z = rng.standard_normal(lay.size)
        for _ in range(4):
            z = solve_sparse(M, z, **LU_OPTIONS["BPC"])
            z /= np.linalg.norm(z)
        psi = z[:-1] / np.linalg.norm(z[:-1])
        return np.append(psi, 0.0)

    # --- location ----------------------------------------------------------------------------------
    def aux_on_mesh(self, aux: np.ndarray, old: Mesh, new: Mesh) -> np.ndarray:
        """The eigenfunction part ``aux`` of a solution on mesh ``old`` interpolated onto ``new`` (the
        collocation polynomials of its profiles evaluated at ``new``'s nodes, the end node kept: the
        eigenfunctions of PD and NS are not periodic; the scalars kept): the guess for the system of
        ``new``'s size (LPC, PD, NS)."""
        n, size = self.layout.n_states, old.n_nodes * self.layout.n_states
        blocks = [
            aux[k * size : (k + 1) * size].reshape(old.n_nodes, n)
            for k in range(2 if self.kind == "NS" else 1)
        ]
        moved = [np.vstack([old.evaluate(b, new.nodes[:-1]), b[-1]]).ravel() for b in blocks]
        return np.concatenate([*moved, aux[len(blocks) * size :]])

    def locate(
        self,
        x: np.ndarray,
        mesh: Mesh,
        params: np.ndarray,
        reference: np.ndarray,
        aux: np.ndarray | None = None,
        max_iter: int = LOCATE_ITERATIONS,
    ) -> np.ndarray:
        """Newton on the square system (``m = 1``) from the orbit ``x = [y, T, lambda]`` and the
        eigenfunction guess ``aux`` (by default :meth:`initial_aux`), at most ``max_iter`` iterations.

        ``params`` is the full parameter vector and ``reference`` the phase reference profile.
        Returns ``[y, T, lambda, aux]``; :class:`ConvergenceError` when Newton does not converge.
        """
        if self.n_free != 1:
            raise InputError("locate needs the system with one free parameter")
        orbit_data = self.layout.pack_data(mesh, params, reference)
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                aux = self.initial_aux(x, orbit_data) if aux is None else aux
        except (RuntimeError, ValueError) as exc:  # a singular matrix of the inverse iteration
            raise ConvergenceError(f"no eigenfunction guess for the {self.kind} system ({exc})") from None
        data = np.concatenate([orbit_data, self.references(aux)])
        what = {"LPC": "fold of cycles (LPC)", "PD": "period doubling (PD)", "NS": "torus (NS)",
                "BPC": "branch point of cycles (BPC)"}[self.kind]  # fmt: skip
        return newton(
            lambda u: (self.H(u, data), self.H_u(u, data)),
            np.concatenate([x, aux]),
            NEWTON_TOL,
            NEWTON_TOL,
            max_iter,
            what,
            lu_options=LU_OPTIONS.get(self.kind),
        ).x


def floquet_eigenfunction(J: sp.spmatrix, n: int, ncol: int, ntst: int, mu: complex) -> np.ndarray:
    """The Floquet eigenfunction ``v`` of multiplier ``mu`` along an orbit, node-major as the profile.

    ``v`` solves the collocated variational equation (the collocation rows of the orbit's Jacobian
    ``J``, profile columns) with ``v(1) = mu v(0)``: a matrix singular when ``mu`` is a multiplier,
    whose (near) null vector four steps of inverse iteration find. Scaled to ``|v| = 1``.
    """
    rows, size = n * ntst * ncol, n * (ntst * ncol + 1)
    A = sp.csr_matrix(J)[:rows, :size]
    eye = sp.identity(n, format="csr")
    end = sp.hstack([-mu * eye, sp.csr_matrix((n, size - 2 * n)), eye], format="csr")
    M = sp.vstack([A.astype(complex), end], format="csc")
    x = np.random.default_rng(1).standard_normal(size).astype(complex)
    for _ in range(4):
        x = solve_sparse(M, x)
        x /= np.linalg.norm(x)
    return x * np.exp(-1j * np.angle(x[np.argmax(np.abs(x))]))  # its largest entry real


def resonance_angles(theta: float) -> dict[str, float]:
    """The strong-resonance test values of an NS point of angle ``theta`` (``k = cos theta``).

    R1 (1:1, ``k = 1``) and R2 (1:2, ``k = -1``): ``sin theta`` where ``k > 0`` resp. ``k < 0``
    (NaN elsewhere, so that only the right resonance is seen); R3 (1:3): ``k + 1/2``; R4 (1:4): ``k``.
    """
    k, s = float(np.cos(theta)), float(np.sin(theta))
    return {"R1": s if k > 0 else np.nan, "R2": s if k < 0 else np.nan, "R3": k + 0.5, "R4": k}


def signed_mean(factors: np.ndarray, log_moduli: np.ndarray | None = None) -> float:
    """The sign of the (real part of the) product of ``factors`` times their geometric mean modulus:
    the product's zeros and sign changes, finite where multipliers are huge (near a homoclinic orbit).
    ``log_moduli``, if given, are the factors' ``log |f|`` (``factors`` then of unit modulus)."""
    if factors.size == 0:
        return 1.0
    if log_moduli is None:
        mags = np.abs(factors)
        if np.any(mags == 0) or not np.all(np.isfinite(mags)):
            return 0.0 if np.any(mags == 0) else float(np.sign(np.real(np.prod(np.sign(factors)))))
        factors, log_moduli = factors / mags, np.log(mags)
    if np.any(np.isneginf(log_moduli)):
        return 0.0
    return float(np.sign(np.real(np.prod(factors))) * np.exp(min(np.mean(log_moduli), 700.0)))


def pair_products(mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The factors ``mu_i mu_j - 1`` (``i < j``) as unit phases and log moduli, where the product of
    two huge multipliers overflows, ``mu_i mu_j`` itself (the 1 is then far below rounding)."""
    i, j = np.triu_indices(mu.size, 1)
    a, b = mu[i], mu[j]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        f = a * b - 1.0
        big = ~np.isfinite(f)
        logs = np.where(big, np.log(np.abs(a)) + np.log(np.abs(b)), np.log(np.abs(f)))
        phases = np.where(big, a / np.abs(a) * (b / np.abs(b)), f / np.where(f == 0, 1.0, np.abs(f)))
    return phases, logs


def _without_nearest(mu: np.ndarray, targets: Sequence[complex]) -> np.ndarray:
    """``mu`` without the multiplier nearest each of ``targets`` in turn (each taken once)."""
    rest = np.asarray(mu, complex)
    for target in targets:
        rest = np.delete(rest, np.argmin(np.abs(rest - target)))
    return rest


def fold_torus_test(kind: str, multipliers: np.ndarray, theta: float = 0.0) -> float:
    """The fold-torus (LPNS) test of a point of an LPC or NS curve from its Floquet multipliers.

    NS curve (pair ``exp(+-i theta)``): with the pair set aside, ``Re(m1 + m2) - 2`` for the two
    multipliers nearest 1 (the trivial one and the one that reaches 1 at a fold). LPC curve (1 double):
    with the two nearest 1 set aside, the sign of the product of ``m_i m_j - 1`` over the pairs
    ``i < j`` of the rest (:func:`pair_products`) times the smallest factor's modulus: continuous (the
    sign flips only where a factor vanishes) and linear at a simple zero, where a pair
    ``m_i m_j = 1`` forms (a torus pair on the unit circle, or a real neutral saddle, which
    :func:`torus_pair` tells apart).
    """
    mu = np.asarray(multipliers, complex)
    if kind == "NS":
        near = _without_nearest(mu, (np.exp(1j * theta), np.exp(-1j * theta)))
        return float(np.sum(near[np.argsort(np.abs(near - 1.0))[:2]]).real - 2.0)
    rest = _without_nearest(mu, (1.0, 1.0))
    if rest.size < 2:
        return float("nan")
    phases, logs = pair_products(rest)
    return float(np.sign(np.real(np.prod(phases))) * np.exp(min(np.min(logs), 700.0)))


def torus_pair(multipliers: np.ndarray, tol: float = 1e-4) -> complex | None:
    """The multiplier of a complex pair within ``tol`` of the unit circle (upper half plane), if any."""
    mu = np.asarray(multipliers, complex)
    pairs = mu[(mu.imag > tol) & (np.abs(np.abs(mu) - 1.0) < tol)]
    return complex(pairs[np.argmin(np.abs(np.abs(pairs) - 1.0))]) if pairs.size else None


def folded_angle(theta: float) -> float:
    """``theta`` reduced to ``[0, pi]`` (the pair ``exp(+-i theta)`` is the same)."""
    return float(abs(np.angle(np.exp(1j * theta))))
