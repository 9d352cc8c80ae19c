"""Periodic orbits as a continuation problem: collocation, phase reference, remeshing, Floquet output.

Unknowns ``u = [profile, T, lambda]`` and residual ``G(u) = 0`` as in
:mod:`flutter_casadi.periodic.collocation.system`; the integral phase condition is taken against the
previous accepted orbit, which :meth:`PeriodicProblem.accept` updates after every step, and every
``adapt_every`` steps it also equidistributes the mesh (:mod:`.collocation.mesh`) and interpolates
the orbit and tangent onto it. Every point carries its Floquet multipliers (:mod:`.collocation.floquet`),
its stability (all nontrivial ``|mu| < 1``), the distance of the trivial multiplier from 1 and the
mesh error estimate. Test functions between points:

    LPC: the parameter component of the tangent, ``t_lambda`` (a fold of cycles turns the branch);
    PD:  ``prod (1 + mu)`` over the nontrivial real multipliers (one passes through -1);
    NS:  ``prod_{i<j} (mu_i mu_j - 1)`` over the nontrivial multipliers (a complex pair crosses the
         unit circle; a real pair with ``mu_i mu_j = 1``, a neutral saddle, is rejected on location);
    BPC: ``sign det [G_u; (W t)^T]`` (changes only where branches of cycles cross).

Each detection is located by Newton on its own defining system
(:mod:`flutter_casadi.periodic.defining_systems`) from the orbit interpolated between the two
points; a detection whose system does not converge there is dropped, with a note in
:attr:`PeriodicProblem.dropped`.

Start an orbit family with :meth:`PeriodicProblem.from_hopf` or :meth:`PeriodicProblem.from_orbit`
(or restart a saved point: ``PeriodicProblem(model, param, params, Mesh(point.info["mesh"], ncol),
point.u)``); the families and their ends are in :mod:`flutter_casadi.periodic.families`, the
simulated start and the period-doubled start in :mod:`flutter_casadi.periodic.switching`.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from functools import cached_property

import casadi as ca
import numpy as np

from ..core.branch import Point, SpecialPoint, Stop, StopReason
from ..core.continuation import arclength_system, locate_on_branch, tangent_at
from ..core.newton import newton
from ..core.problem import ContinuationProblem, Event
from ..core.scales import check_scale, natural_expression, to_internal, to_natural
from ..core.sparse import determinant_sign, log_determinant, solve_sparse, unit
from ..errors import ConvergenceError, InputError, SingularSolutionError
from ..model.ode import Model
from .collocation.floquet import floquet_multipliers, liouville_product, trivial_index
from .collocation.mesh import (
    NTST_MAX,
    Mesh,
    adapt_mesh,
    defect_errors,
    intervals_for,
    on_ladder,
    shifted,
)
from .collocation.system import CollocationSystem, OrbitLayout
from .defining_systems import (
    REFINED_ITERATIONS,
    CycleBifurcationSystem,
    defining_system,
    folded_angle,
    pair_products,
    signed_mean,
)

NEWTON_TOL = 1e-10
ANGLE_TOL = 1e-4  # an NS point with sin(theta) below this is the multiplier +-1, not a torus
TRIVIAL_TOL = 0.1  # an NS point needs a multiplier this near 1 besides its pair (the trivial one)
SHRUNK = 0.01  # a located orbit this much smaller than both points' is the Hopf point, no bifurcation
# the BPC test's zero: the correction onto the branch is singular at it (the bordered G_u is the test's
# matrix), so the search may end interpolating between bracket ends this fraction of a step apart;
# there the tangent of a zero that is no crossing (the row normal to it, at a sharp fold) is this near
# normal to the row
CROSSING_BRACKET, CROSSING_COSINE = 0.05, 1e-3
GRADINGS = 8  # at most, mesh adaptations (each corrected) of an orbit at a given value
HOM_TOL = 1e-7  # a parameter moving less than this (relative) while the period doubles: HOM
TAIL_TOL = 100 * HOM_TOL  # past the HOM threshold, detections within this drift are on the tail
VERTICAL = 1e-9  # a family whose parameter moved less than this (relative) while it grew is vertical
# a special point located again on a finer mesh whose period moved by more than this (relative) is
# another point (at a fold the orbit moves much more than the parameter under a refinement: 5e-3 was
# seen where the fold's parameter moved 1e-5)
REFINED_REACH = 0.05
# a location whose orbit's estimated mesh error is this many times the mesh tolerance, and which is not
# located again on a finer mesh, is a solution of the discretisation only (figure 14's fold at
# K_psi = 0.18 from a long step: error 6.5e-4 against 1e-6, its K_theta 4.3e-5 off): the next start
UNRESOLVED = 100.0
# collocation systems a problem keeps (the most recently used): the branch's mesh size and the one a
# location switches to and back from (on_mesh); each holds patterns of its size (25 MB at NTST 80 for
# 18 states), and a family's adaptations and its special points' refinements meet a dozen sizes
MESH_SYSTEMS_KEPT = 2


def orbit_samples(point: Point, n_states: int, samples: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)``: the collocation polynomial of a computed orbit at ``samples`` times over one period."""
    mesh = Mesh(point.info["mesh"], point.info["ncol"])
    profile = np.asarray(point.u[: mesh.nodes.size * n_states]).reshape(-1, n_states)
    tau = np.linspace(0.0, 1.0, samples)
    return tau * point.values["period"], mesh.evaluate(profile, tau)


class PeriodicProblem(ContinuationProblem):
    """Periodic orbits of ``model`` with ``param`` free and the other parameters at ``params``.

    ``u`` is a first orbit on ``mesh`` (it becomes the phase reference). ``adapt_every`` accepted
    steps between mesh adaptations (0: never). ``max_period`` and ``state_bounds`` end the branch
    (:meth:`stop_reason`). ``scale="log"`` carries ``q = log10(param)`` in ``u`` (for a parameter
    spanning decades); points and special points report ``param`` itself.
    """

    kind = "periodic"
    test_names = ("LPC", "PD", "NS", "BPC")
    uses_determinant = True
    # families let their meshes lag the orbits between adaptations (adapting at every miss moved the
    # figure 14 folds the fold curves start from, which then ended on corrector failures and max steps)
    adapt_on_miss = False
    # lu_options: the project's defaults (partial pivoting). Threshold pivoting (0.1) is faster still
    # on the figure 9 family, but near a homoclinic orbit its less accurate solves end the figure 12
    # bowtie family early (HOM at 0.3684, not 0.366)

    def __init__(
        self,
        model: Model,
        param: str,
        params: Mapping[str, float] | None,
        mesh: Mesh,
        u: np.ndarray,
        adapt_every: int = 3,
        scale: str = "linear",
    ):
        check_scale(param, scale)
        self.model = model
        self.scale = scale
        self.parameters = [param]
        self._scaled = _on_scale(model, param, scale)
        self._systems: OrderedDict[int, CollocationSystem] = OrderedDict()  # by NTST, least recent first
        self.mesh = mesh
        self.state_names = list(model.states)
        self.params = model.parameter_dict(model.parameter_vector(params))
        self.reference = self.layout.profile_of(u).copy()
        self.adapt_every = adapt_every
        self.mesh_tol: float | None = None  # with a tolerance, each adaptation also chooses NTST
        self.period_marks: tuple[float, ...] = ()  # periods labelled UZ on the family
        self.steps = 0
        self.start = np.array(u, dtype=float)
        self.start_mesh = mesh  # the mesh of start
        self.start_direction: np.ndarray | None = None
        self.max_period: float | None = None  # an orbit of longer period ends the branch (HOM)
        self.min_period: float | None = None  # an orbit of shorter period ends it (kept in shortened)
        self.shortened: np.ndarray | None = None
        self.homoclinic_after: float | None = None  # beyond this period, a converged parameter is HOM
        self.homoclinic_error: float | None = None  # the HOM parameter's drift over the last doubling
        self.period_scale = float(u[self.layout.period])  # the last accepted orbit's period (weights)
        self.state_bounds: dict[str, float] = {}  # an orbit leaving one ends the branch
        self.blown_up: np.ndarray | None = None  # the orbit whose period passed max_period
        self.end_on_collapse = False  # a family from a Hopf point: end where it shrinks back
        self.collapsed: np.ndarray | None = None  # the orbit that shrank back onto an equilibrium
        self._ranges: list[np.ndarray] = []  # max - min per state of each accepted orbit
        self._lambdas: list[float] = []  # the continuation parameter of each accepted orbit
        self._periods: list[float] = []  # and its period
        self.vertical_bpc: np.ndarray | None = None  # a vertical family's branch point of cycles
        self.dropped: list[str] = []  # detections whose defining system did not converge
        self._located: list[tuple[str, float, float]] = []  # (type, parameter, period) located so far
        self._folds: list[float] = []  # the parameter (natural) at each LPC detected so far
        self._recent: list[tuple[Mesh, np.ndarray]] = []  # the last three accepted orbits, on their meshes

    def _finish(self) -> None:
        """Sizes only: ``G`` and ``G_u`` are evaluated by the collocation system's numeric kernels."""
        self.n_unknowns, self.n_equations = self.layout.size, self.layout.size - 1

    @property
    def mesh(self) -> Mesh:
        """The current collocation mesh; setting one of another NTST switches the collocation system
        (and so the unknowns' layout and size). The systems of the last :data:`MESH_SYSTEMS_KEPT`
        sizes are kept for reuse, older ones dropped (built again if met again)."""
        return self._mesh

    @mesh.setter
    def mesh(self, mesh: Mesh) -> None:
        self._mesh = mesh
        system = self._systems.get(mesh.ntst)
        if system is None:
            system = self._systems[mesh.ntst] = CollocationSystem(
                self._scaled, self.parameters[0], mesh.ntst, mesh.ncol
            )
        self._systems.move_to_end(mesh.ntst)
        while len(self._systems) > MESH_SYSTEMS_KEPT:
            self._systems.popitem(last=False)
        if getattr(self, "system", None) is system:
            return
        self.system, self.layout = system, system.layout
        self.parameter_index = self.layout.parameter
        self._finish()
        for derived in ("residual", "jacobian", "evaluators", "_second_derivative"):
            self.__dict__.pop(derived, None)  # built again, for this system, on first use

    residual = cached_property(lambda self: self.system.residual)  # symbolic, built on first use
    jacobian = cached_property(lambda self: self.system.jacobian)

    @cached_property
    def evaluators(self):
        """The collocation system's numeric kernels, unless a subclass set a residual of its own."""
        own = self.__dict__.get("residual")
        if own is None or own is self.system.residual:
            return self.system.numeric.residual, self.system.numeric.jacobian
        return ContinuationProblem.evaluators.func(self)

    def bordered_jacobian(self, u: np.ndarray, row: np.ndarray):
        if self.evaluators[1] == self.system.numeric.jacobian:  # the kernels' own bordered pattern
            return self.system.numeric.bordered_jacobian(u, self.data(), row)
        return super().bordered_jacobian(u, row)

    @property
    def structure(self) -> tuple:
        """Problems of one model, free parameters, scale and mesh size share their residual's graph."""
        return (
            type(self).__name__,
            self.model,
            tuple(self.parameters),
            self.mesh.ntst,
            self.mesh.ncol,
            self.scale,
        )

    def unknown_name(self, index: int) -> str:
        if index == self.layout.period:
            return "period"
        if index == self.parameter_index:
            return self.parameters[0]
        node, state = divmod(index, self.layout.n_states)
        return f"{self.state_names[state]}(tau = {self.mesh.nodes[node]:.6g})"

    def natural(self, u: np.ndarray) -> float:
        """The continued parameter's value at ``u`` (undoing its scale)."""
        return to_natural(u[self.parameter_index], self.scale)

    def report_value(self, index: int, value: float) -> float:
        return to_natural(value, self.scale) if index == self.parameter_index else value

    # --- data, weights, solving --------------------------------------------------------------
    def data(self) -> np.ndarray:
        return self.layout.pack_data(self.mesh, self.model.parameter_vector(self.params), self.reference)

    def weights(self) -> np.ndarray:
        """Profile entries weighted by their share of ``tau`` (so the profile counts as ``int |y|^2``), the
        period by ``1 / T^2`` of the last accepted orbit (so that a period growing without bound toward
        a homoclinic orbit is stepped in ``log T``), the parameter by 1; computed once per mesh and
        period scale (read-only)."""
        key = (self.mesh, self.period_scale)
        cached, w = self.__dict__.get("_weights", (None, None))
        if cached != key:
            w = np.ones(self.layout.size)
            w[self.layout.profile] = np.repeat(self.mesh.node_shares, self.layout.n_states)
            w[self.layout.period] = 1.0 / self.period_scale**2  # the period counts relatively: dT / T
            w.flags.writeable = False
            self._weights = (key, w)
        return w

    def size(self, u: np.ndarray) -> float:
        """The orbit's size for the engine's step control: its largest state range."""
        return float(np.max(self.ranges(u)))

    def correct(self, guess: np.ndarray, row: np.ndarray, what: str = "periodic orbit") -> np.ndarray:
        """Newton on the engine's square system ``[G(u); row . (u - guess)] = 0`` from ``guess``."""
        system = arclength_system(self, row, guess)
        return newton(
            system, guess, NEWTON_TOL, NEWTON_TOL, max_iter=20, what=what, lu_options=self.lu_options
        ).x

    def orbit_at(self, guess: np.ndarray, key: str, value: float) -> np.ndarray | None:
        """The orbit near ``guess`` whose parameter (``key`` its name) or period (``key == "period"``)
        is ``value``, on a mesh graded to it: corrected, then remeshed and corrected again until the
        other of the two moves less than ``1e-10`` (relative), at most :data:`GRADINGS` times (a
        branch's meshes lag its orbits); None if Newton fails. The problem is left on that mesh."""
        target = value if key == "period" else to_internal(value, self.scale)

        def indices() -> tuple[int, int]:  # (the pinned, the other) in the current mesh's layout
            period, parameter = self.layout.period, self.parameter_index
            return (period, parameter) if key == "period" else (parameter, period)

        def pinned(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            u = np.array(u, float)
            u[indices()[0]] = target
            return u, unit(self.layout.size, indices()[0])

        try:
            u = self.correct(*pinned(guess), "orbit at a given value")
            for _ in range(GRADINGS):
                before = u[indices()[1]]
                u = self.correct(*pinned(self.remesh(u)), "orbit at a given value")
                if abs(u[indices()[1]] - before) <= 1e-10 * (1 + abs(before)):
                    break
        except ConvergenceError:
            return None
        return u

    def fix_parameter(self) -> np.ndarray:
        """The row that keeps the continuation parameter fixed in :meth:`correct`."""
        row = np.zeros(self.layout.size)
        row[self.parameter_index] = 1.0
        return row

    def remesh(self, u: np.ndarray, tangent: np.ndarray | None = None, ntst: int | None = None):
        """Equidistribute the mesh for orbit ``u`` on ``ntst`` intervals (default: with ``mesh_tol``, the
        number that meets it, :meth:`intervals_needed`); returns ``u`` (and ``tangent``) on the new mesh."""
        old, lay = self.mesh, self.layout
        errors = self.interval_errors(u)
        ntst = ntst or self.intervals_needed(u, errors)
        new, profile = adapt_mesh(old, lay.profile_of(u), ntst, errors, self.mesh_tol)
        self.mesh = new
        u = self.layout.pack(profile, *u[lay.period :])
        self.reference = profile.copy()
        if tangent is None:
            return u
        return self._on_new_mesh(u, self._onto_mesh(tangent, old))

    def _on_new_mesh(self, u: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The interpolated orbit ``u`` corrected onto the new mesh's discretisation (on the plane
        normal to ``tangent``) and that discretisation's own tangent there, oriented along ``tangent``:
        near a sharp turn of the family (a freeplay corner) the interpolated tangent can differ from it
        by tenths of a radian, a turn the engine's steps could not shrink. Where the correction fails
        or moves ``T`` or the parameter too far (:func:`~.collocation.mesh.shifted`: Newton left for
        another solution, such as an equilibrium's constant orbit), the interpolated pair."""
        w = self.weights()
        t = tangent / np.sqrt(np.sum(w * tangent * tangent))
        scalars = [self.layout.period, self.parameter_index]
        try:
            corrected = self.correct(u, w * t, "orbit on the new mesh")
            if shifted(u[scalars], corrected[scalars]):
                return u, t
            u = corrected
            return u, tangent_at(self, u, t)
        except (ConvergenceError, RuntimeError, ValueError):
            return u, t

    def interval_errors(self, u: np.ndarray) -> np.ndarray:
        """The estimated error each interval adds to orbit ``u``, relative to the state ranges
        (:func:`~flutter_casadi.periodic.collocation.mesh.defect_errors`); the last ones kept (an
        accepted point asks for them to choose its mesh, then for its output)."""
        last = self.__dict__.get("_last_errors")
        if last is not None and last[:2] == (self.mesh, self.params) and np.array_equal(last[2], u):
            return last[3]
        errors = defect_errors(self.system.defects(*self.periodic_pair(u)), self.layout.profile_of(u))
        self._last_errors = (self.mesh, dict(self.params), np.array(u, float), errors)
        return errors

    def intervals_needed(self, u: np.ndarray, errors: np.ndarray | None = None) -> int:
        """The NTST for orbit ``u``: with ``mesh_tol``, that of the mesh meeting it
        (:func:`~flutter_casadi.periodic.collocation.mesh.required_intervals` from the current
        mesh's :meth:`interval_errors`), changed only where the
        current mesh misses the tolerance or has over twice the intervals needed; within
        ``[NTST_MIN, NTST_MAX]``. Without ``mesh_tol``, the current NTST."""
        if self.mesh_tol is None:
            return self.mesh.ntst
        errors = self.interval_errors(u) if errors is None else errors
        return intervals_for(self.mesh, errors, self.mesh_tol)

    def refine(self, u: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Twice the intervals for orbit ``u`` (the engine's response to a corrector failing at small
        steps), unless the mesh is fixed (no ``mesh_tol``) or at ``NTST_MAX``."""
        if self.mesh_tol is None or 2 * self.mesh.ntst > NTST_MAX:
            return None
        return self.remesh(u, tangent, on_ladder(2 * self.mesh.ntst))

    def _onto_mesh(self, u: np.ndarray, old: Mesh) -> np.ndarray:
        """``u`` (or a tangent) given on mesh ``old`` (of any NTST), interpolated onto the current mesh."""
        n = self.layout.n_states
        profile = np.asarray(u[: old.n_nodes * n]).reshape(old.n_nodes, n)
        return self.layout.pack(old.evaluate(profile, self.mesh.nodes), *u[old.n_nodes * n :])

    def on_current(self, point: Point) -> np.ndarray:
        """``point.u`` interpolated onto the current mesh (points keep the mesh they were computed on)."""
        if np.array_equal(point.info["mesh"], self.mesh.points):
            return point.u
        return self._onto_mesh(point.u, Mesh(point.info["mesh"], point.info["ncol"]))

    def end_of_branch(self, u: np.ndarray) -> Stop | None:
        """Why the corrected orbit ``u`` ends the branch, if it does (the engine's stop hook).

        A period above ``max_period`` (the orbit is kept in ``blown_up``: the family's end at a
        homoclinic orbit, labelled HOM by :func:`~flutter_casadi.periodic.families.continue_orbits`)
        or below ``min_period`` (kept in ``shortened``),
        a vertical family past its branch point of cycles (:meth:`is_vertical`), or, with
        ``end_on_collapse``, an orbit that shrank back onto an equilibrium (:meth:`has_collapsed`).
        (A state leaving its bound in ``state_bounds`` ends the branch on the bound:
        :meth:`bound_excess`.)
        """
        T = u[self.layout.period]
        if self.homoclinic_after is not None and self.homoclinic_after < T:
            drift = self.parameter_drift(u)
            if drift is not None and drift <= HOM_TOL * (1 + abs(self.natural(u))):
                self.blown_up, self.homoclinic_error = np.array(u, float), drift
                return Stop(
                    StopReason.HOMOCLINIC,
                    f"period {T:.6g}: the parameter moved {drift:.2g} while the period doubled",
                )
        if self.max_period is not None and self.max_period < T:
            self.blown_up, self.homoclinic_error = np.array(u, float), self.parameter_drift(u)
            return Stop(StopReason.HOMOCLINIC, f"period {T:.6g} above max_period = {self.max_period:.6g}")
        if self.min_period is not None and self.min_period > T:
            self.shortened = np.array(u, float)
            return Stop(StopReason.RANGE_END, f"period {T:.6g} below min_period = {self.min_period:.6g}")
        if self.vertical_bpc is not None:
            return Stop(
                StopReason.SPECIAL_POINT,
                "the vertical family (of the linear centre at a degenerate Hopf point) passed its branch "
                "point of cycles, where the family that leaves the Hopf point crosses it",
            )
        if self.end_on_collapse and self.has_collapsed(u):
            return Stop(StopReason.COLLAPSED, "the orbits shrank onto the equilibrium")
        return None

    def bound_excess(self, u: np.ndarray) -> tuple[Callable[[np.ndarray], float], str] | None:
        """The first bound of ``state_bounds`` that orbit ``u`` leaves: ``max_t |y_s(t)| - bound`` (of
        the collocation polynomials, :meth:`~.collocation.mesh.Mesh.extrema`) and ``|NAME| <= bound``;
        None within them all."""
        for name, bound in self.state_bounds.items():
            index = self.state_names.index(name)

            def excess(v: np.ndarray, index: int = index, bound: float = bound) -> float:
                hi, lo = self.mesh.extrema(self.layout.profile_of(v))
                return max(float(hi[index]), -float(lo[index])) - bound

            if excess(u) > 0:
                return excess, f"|{name}| <= {bound:g}"
        return None

    def inadmissible(self, u: np.ndarray) -> str | None:
        """A non-positive period: the corrector reached the constant orbits of an equilibrium, which
        solve the collocation equations for any ``T`` (seen near a homoclinic orbit, where a step
        from a small orbit landed at ``T < 0`` hundreds of units of the parameter away)."""
        T = u[self.layout.period]
        return None if T > 0 else f"the period {T:.4g} is not positive"

    def _on_homoclinic_tail(self, u: np.ndarray) -> bool:
        """Whether orbit ``u``, on a family tested for HOM past half its HOM threshold, is on the
        family's tail toward a homoclinic orbit: its parameter converged to within ``TAIL_TOL`` over
        the last doubling of the period, or the family's last two folds (LPC detections) that close:
        on a Shil'nikov approach the parameter oscillates about its limit with shrinking amplitude,
        so that two consecutive folds bracket it and all that follows. Detections there are within
        ``TAIL_TOL`` of the family's end, where they are dropped once it ends at HOM, and their
        systems nearly singular."""
        if self.homoclinic_after is None or u[self.layout.period] <= 0.5 * self.homoclinic_after:
            return False
        near = TAIL_TOL * (1 + abs(self.natural(u)))
        if len(self._folds) >= 2 and abs(self._folds[-1] - self._folds[-2]) <= near:
            return True
        drift = self.parameter_drift(u)
        return drift is not None and drift <= near

    def parameter_drift(self, u: np.ndarray) -> float | None:
        """``|lambda(u) - lambda_k|`` (natural units) for the last accepted orbit ``k`` of at most half
        ``u``'s period, or None if there is none: how far the parameter still moves as the period grows."""
        T = u[self.layout.period]
        earlier = [k for k, Tk in enumerate(self._periods) if Tk <= 0.5 * T]
        if not earlier:
            return None
        lam = to_natural(self._lambdas[earlier[-1]], self.scale)
        return abs(self.natural(u) - lam)

    def is_vertical(self) -> bool:
        """Whether the family so far is vertical: its parameter has stayed at its first value (to
        :data:`VERTICAL`) while its amplitude grew tenfold, the family of a linear centre at a
        degenerate Hopf point (van der Pol's at mu = 0), which every orbit family leaving that point
        crosses at a branch point of cycles."""
        if len(self._ranges) < 3:
            return False
        lam = np.array(self._lambdas)
        grown = np.max(self._ranges[-1]) > 10 * np.max(self._ranges[0])
        return bool(grown and np.ptp(lam) <= VERTICAL * (1 + abs(lam[0])))

    def ranges(self, u: np.ndarray) -> np.ndarray:
        """``max - min`` of each state over the orbit ``u`` (at its nodes)."""
        return np.ptp(self.layout.profile_of(u), axis=0)

    def restart(self) -> None:
        """Back to the start orbit (its mesh and phase reference) with no step taken and no end met:
        before each family, and each half of one traced both ways."""
        self.mesh, self.steps, self._recent = self.start_mesh, 0, []
        self.reference = self.layout.profile_of(self.start).copy()
        self.blown_up = self.collapsed = self.vertical_bpc = None
        self._ranges, self._lambdas, self._periods, self._located, self._folds = [], [], [], [], []
        self.homoclinic_error = None
        self.period_scale = float(self.start[self.layout.period])

    def has_collapsed(self, u: np.ndarray) -> bool:
        """Whether the family shrank back onto an equilibrium at orbit ``u`` or just before it.

        With the amplitude ``max_s r_s / R_s`` of each orbit (``r_s = max - min`` of state ``s``
        over the orbit, ``R_s`` its largest on the branch so far), once some orbit's has passed ten
        times the first orbit's: ``u``'s below four times the first orbit's (``collapsed`` is
        ``u``), or the last accepted orbit's a minimum (under a quarter of the largest) smaller than
        its difference to one of its neighbours, ``u`` included: the amplitude went through zero
        between steps, the family through the Hopf point (``collapsed`` is that orbit, the branch's
        last point).

        A family from a Hopf point that reaches another one runs on through it, along the same
        orbits with their phase shifted, unless it ends there; near that end the freeplay Hopf points
        are nearly degenerate, the steps tiny and the tests noise.
        """
        if not self._ranges:
            return False
        r = np.array([*self._ranges, self.ranges(u)])
        amplitude = np.max(r / np.maximum(r.max(axis=0), 1e-300), axis=1)
        if not np.any(amplitude > 10 * amplitude[0]):
            return False
        if amplitude[-1] < 4 * amplitude[0]:
            self.collapsed = np.array(u, float)
            return True
        if amplitude.size >= 3:
            before, low, after = amplitude[-3:]
            # a minimum that a straight line from either side takes through zero: it passed the Hopf point
            minimum = low <= before and low <= after
            if minimum and low < max(before - low, after - low) and low < 0.25 * np.max(amplitude):
                if not self._recent:
                    return False
                mesh, orbit = self._recent[-1]
                self.collapsed = orbit if mesh is self.mesh else self._onto_mesh(orbit, mesh)
                return True
        return False

    def accept(self, u: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Update the phase reference; equidistribute the mesh every ``adapt_every`` steps, at once on
        the intervals the orbit needs for ``mesh_tol`` where that number changes, and (with
        ``adapt_on_miss``) wherever the orbit misses the tolerance on its mesh."""
        self.steps += 1
        self._ranges.append(self.ranges(u))
        self._lambdas.append(float(u[self.parameter_index]))
        self._periods.append(float(u[self.layout.period]))
        self.period_scale = self._periods[-1]
        need = self.intervals_needed(u)
        missed = self.adapt_on_miss and self.mesh_tol is not None
        due = self.adapt_every and (
            self.steps % self.adapt_every == 0 or (missed and np.max(self.interval_errors(u)) > self.mesh_tol)
        )
        if need != self.mesh.ntst or due:
            u, tangent = self.remesh(u, tangent, need)
        else:
            self.reference = self.layout.profile_of(u).copy()
        self._recent = [*self._recent[-2:], (self.mesh, np.array(u, float))]
        return u, tangent

    # --- output ------------------------------------------------------------------------------
    def multipliers(self, u: np.ndarray) -> np.ndarray:
        """The Floquet multipliers of orbit ``u``, by decreasing modulus (:meth:`floquet`)."""
        return self.floquet(u)[0]

    def floquet(self, u: np.ndarray) -> tuple[np.ndarray, float]:
        """The Floquet multipliers of orbit ``u`` (by decreasing modulus) and the error of the trivial
        one as the periodic Schur form of the collocation's transfer matrices computes it (the
        discretisation's accuracy). For a planar system the multipliers are ``1`` and Liouville's
        ``exp(int_0^T tr f_y dt)`` (their product), a quadrature that stays accurate where the
        monodromy matrix does not (a canard's repelling stretches amplify its errors by ``e^T``)."""
        n = self.layout.n_states
        uu, data = self.periodic_pair(u)
        mu = floquet_multipliers(self.system.jacobian_blocks(uu, data), n)
        error = float(abs(mu[trivial_index(mu)] - 1.0))
        if n == 2:
            product = liouville_product(self.mesh, self.layout.profile_of(u), float(uu[self.layout.period]),
                                        self.model.divergence, self.natural_parameters(u))  # fmt: skip
            mu = np.array(sorted([1.0, product], key=abs, reverse=True), dtype=complex)
        return mu, error

    def periodic_pair(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(u, data)`` of the collocation system (``u = [profile, T, param]``) for this problem's
        unknowns ``u``: the system's defects, transfer matrices and error estimates are evaluated there
        (a subclass with other unknowns maps them)."""
        return u, self.data()

    def natural_parameters(self, u: np.ndarray) -> np.ndarray:
        """The model's parameter vector at ``u`` (natural units)."""
        return self.model.parameter_vector({**self.params, self.parameters[0]: self.natural(u)})

    def orbit_data(self, u: np.ndarray) -> dict:
        """Period, max/min per state, multipliers, stability and the accuracy diagnostics of ``u``."""
        profile = self.layout.profile_of(u)
        mu, trivial_error = self.floquet(u)
        k = trivial_index(mu)
        others = np.delete(mu, k)
        hi, lo = self.mesh.extrema(profile)
        return {
            "period": float(u[self.layout.period]),
            "max": dict(zip(self.state_names, map(float, hi), strict=True)),
            "min": dict(zip(self.state_names, map(float, lo), strict=True)),
            "multipliers": mu,
            "stable": bool(np.all(np.abs(others) < 1.0)),
            "trivial_multiplier_error": trivial_error,
            "mesh_error": float(np.max(self.interval_errors(u))),
        }

    def point(self, u: np.ndarray) -> Point:
        d = self.orbit_data(u)
        values = {self.parameters[0]: self.natural(u), "period": d["period"]}
        for name in self.state_names:
            values[f"max_{name}"], values[f"min_{name}"] = d["max"][name], d["min"][name]
        info = {
            "trivial_multiplier_error": d["trivial_multiplier_error"],
            "mesh_error": d["mesh_error"],
            "mesh": self.mesh.points.copy(),
            "ncol": self.mesh.ncol,
        }
        return Point(
            u=np.array(u, float), values=values, stable=d["stable"], spectrum=d["multipliers"], info=info
        )

    def special_point(self, event: Event, index: int) -> SpecialPoint:
        """The special point of ``event``; one located again on a finer mesh (``data["refined"]``,
        :meth:`_refined_location`) reports that location's values, with ``error`` the change the
        refinement made to the parameter, ``orbit_error`` the relative change of the orbit's size
        (:meth:`_orbit_size`) and ``data["orbit"]`` its ``(mesh, orbit)`` (where its
        two-parameter curve starts); ``u`` stays the orbit on the branch's mesh (to restart from)."""
        data = dict(event.data)
        mesh, orbit, error = data.pop("refined", (self.mesh, event.u, None))
        before = self._orbit_size(event.u)
        with self.on_mesh(mesh):
            params = {**self.params, self.parameters[0]: self.natural(orbit)}
            data = {**self.orbit_data(orbit), **data}
            state = self.layout.profile_of(orbit)[0].copy()
            after = self._orbit_size(orbit)
        if error is not None:
            data["error"], data["orbit"] = error, (mesh, orbit)
            data["orbit_error"] = float(np.max(np.abs(after - before) / np.abs(before)))
        return SpecialPoint(event.type, index, params, state, data, event.u.copy())

    def _orbit_size(self, u: np.ndarray) -> np.ndarray:
        """``[T, r]``: the period of orbit ``u`` (on the current mesh) and the largest of its states'
        ranges ``max - min``, whose relative change under a refinement is a special point's
        ``orbit_error`` (at a fold the orbit is less well determined than the parameter)."""
        return np.array([u[self.layout.period], self.ranges(u).max()])

    @contextmanager
    def on_mesh(self, mesh: Mesh) -> Iterator[None]:
        """The problem on ``mesh`` within the block (its mesh and phase reference restored after)."""
        old, reference = self.mesh, self.reference
        self.mesh = mesh
        try:
            yield
        finally:
            self.mesh, self.reference = old, reference

    def _refined_mesh(self, x: np.ndarray) -> tuple[Mesh, np.ndarray] | None:
        """The mesh adapted to orbit ``x`` with twice the intervals and ``x``'s profile on it, where a
        special point at ``x`` is located again for its error; None without ``mesh_tol`` or past
        ``NTST_MAX``."""
        if self.mesh_tol is None or 2 * self.mesh.ntst > NTST_MAX:
            return None
        errors = self.interval_errors(x)
        return adapt_mesh(
            self.mesh, self.layout.profile_of(x), on_ladder(2 * self.mesh.ntst), errors, self.mesh_tol
        )

    def _refined_location(self, name: str, z: np.ndarray) -> tuple[Mesh, np.ndarray, float] | None:
        """The special point ``name`` located at ``z`` (its defining system's solution) again on the
        mesh adapted to its orbit with twice the intervals, from ``z`` interpolated there:
        ``(mesh, orbit, |change of the parameter|)``, the change an estimate of the error of the
        location on the branch's mesh (and a bound on the refined one's). Newton starts from ``z``'s
        eigenfunction interpolated, then from one computed afresh on the finer mesh (near a second
        close special point of its kind, as at twin folds, the interpolated one can lead Newton to
        that one). None without ``mesh_tol`` or where neither start gives the point
        (:meth:`_located_on_finer_mesh`)."""
        x, system = z[: self.layout.size], self.defining_system(name)
        refined = self._refined_mesh(x)
        if refined is None:
            return None
        aux = system.aux_on_mesh(z[system.aux], self.mesh, refined[0])
        return self._located_on_finer_mesh(name, x, refined, (aux, None))

    def _located_on_finer_mesh(
        self, name: str, x: np.ndarray, refined: tuple[Mesh, np.ndarray] | None, starts: Sequence
    ) -> tuple[Mesh, np.ndarray, float] | None:
        """``name`` located on ``refined`` (a finer mesh and orbit ``x``'s profile on it) from ``x``,
        with each of the eigenfunctions ``starts`` in turn (None: computed afresh): ``(mesh, orbit,
        |its parameter - x's|)``; a solution whose period moved by more than :data:`REFINED_REACH`
        from ``x``'s is another point. None if there is no finer mesh or no start gives one."""
        if refined is None:
            return None
        mesh, profile = refined
        tail = x[self.layout.period :]
        with self.on_mesh(mesh):
            guess = self.layout.pack(profile, *tail)
            self.reference = profile.copy()
            params = self.model.parameter_vector(self.params)
            for start in starts:
                try:
                    z = self.defining_system(name).locate(guess, mesh, params, self.reference, start,
                                                          REFINED_ITERATIONS)  # fmt: skip
                except ConvergenceError:
                    continue
                orbit = z[: self.layout.size]
                if self._same_orbit(float(guess[self.layout.period]), orbit):
                    return mesh, orbit, abs(self.natural(orbit) - self.natural(guess))
        return None

    def _same_orbit(self, period: float, orbit: np.ndarray) -> bool:
        """Whether ``orbit`` (on the current mesh), located again from one of period ``period``, is
        within :data:`REFINED_REACH` of it in period."""
        return bool(abs(orbit[self.layout.period] - period) <= REFINED_REACH * abs(period))

    # --- tests and location ------------------------------------------------------------------
    def test_functions(self, point: Point, tangent: np.ndarray) -> dict[str, float]:
        mu = np.delete(point.spectrum, trivial_index(point.spectrum))
        real = mu[mu.imag == 0].real
        fold = float(tangent[self.parameter_index])
        if self.layout.n_states == 2:  # the other multiplier crosses 1 at a fold (and nowhere else)
            fold = float(np.log(max(abs(mu[0]), np.finfo(float).tiny)))  # clear where the tangent's is 1e-11
        return {
            "LPC": fold,
            "PD": signed_mean(1.0 + real),
            "NS": signed_mean(*pair_products(mu)),
            "BPC": float(point.info.get("augmented_det_sign", np.nan)),
        }

    def defining_system(self, kind: str) -> CycleBifurcationSystem:
        """The defining system of ``kind`` (LPC, PD, NS, BPC) in this problem's parameter and mesh size."""
        return defining_system(
            self.model, kind, tuple(self.parameters), (self.scale,), self.mesh.ntst, self.mesh.ncol
        )

    def locate(self, name: str, before: Point, after: Point, tangent: np.ndarray, guess: np.ndarray):
        """The special point ``name`` between two points, by Newton on its defining system (BPC: by
        :meth:`_locate_crossing`, on the branch).

        Newton starts from the orbit on the branch (corrected on the plane normal to the chord)
        where the test's secant between the two points (both put on the current mesh) vanishes
        (half way for LPC and BPC); if it fails from there, from the zero of the test on the branch
        found by the engine's secant search, then from its zero between the point before and the
        one before that, and for LPC then from the points after and before themselves (on the nearly
        nonsmooth freeplay models the systems' second derivatives are large and Newton's reach
        short, at a fold sharp for the step the tangents oriented along the chord put the sign
        change one step earlier than the engine's, and on a coarse mesh a fold at a corner of the
        family can be several close folds, the chord's start between them). Where Newton stops at a
        singular solution (its residual converged, its step not shrinking), only the secant search's
        start is tried after the chord's; an LPC no start locates is kept, unlocated, at the test's
        zero on the branch where the secant search found one (else between its points), and so is
        an NS where a complex pair of multipliers crossed the unit circle between the points. NS is
        rejected without a complex pair near the unit circle (a real pair with ``mu_i mu_j = 1`` is
        a neutral saddle), and where its system converges to ``theta = 0`` or ``pi`` (the
        eigenfunction of the trivial multiplier solves it with ``theta = 0`` on every orbit), or
        where no other multiplier is near 1 (the pair is then the trivial multiplier and a fold's,
        a Jordan block the discretisation has split onto the unit circle). A
        detection whose system converges from no start, or farther than twice the step from it, or
        to a point located before (the branch retracing itself), or to an orbit of a hundredth the
        size of both points' (the family passing through a Hopf point turns back there, and the
        trivial orbits cross it: an LPC and a BPC of the equilibrium itself), is dropped (``None``)
        and noted in :attr:`dropped`.
        """
        if self._on_homoclinic_tail(self.on_current(after)):
            where = f"{self.parameters[0]} = {self.natural(self.on_current(after)):.10g}"
            self.dropped.append(f"{name} detected at {where} on the homoclinic tail not located")
            return None
        if name == "LPC":
            self._folds.append(self.natural(self.on_current(after)))
        if name == "BPC" and not self._crossing_confirmed(before, after):
            where = f"{self.parameters[0]} = {self.natural(self.on_current(after)):.10g}"
            self.dropped.append(
                f"BPC detected at {where} dropped: det [G_u; c^T] with the chord c has one sign at both "
                "points (the tangents' signs disagreed by rounding, as at a fold near a homoclinic orbit)"
            )
            return None
        if name == "NS":
            mu = np.concatenate([before.spectrum, after.spectrum])
            if not np.any((mu.imag != 0) & (np.abs(np.abs(mu) - 1.0) < 0.5)):
                return None
        ua, ub = self.on_current(before), self.on_current(after)
        if name == "BPC":
            return self._locate_crossing(ua, ub)
        w, chord = self.weights(), ub - ua
        step = float(np.sqrt(np.sum(w * chord * chord)))
        fraction = 0.5
        if name in ("PD", "NS"):
            a, b = (self.test_functions(p, tangent)[name] for p in (before, after))
            fraction = a / (a - b)
        where = f"{name} detected at {self.parameters[0]} = {self.natural(ua):.10g}"
        failures = []
        starts = ["chord", "secant search", "secant search a step earlier"]
        starts += ["point after", "point before"] if name == "LPC" else []
        between = None  # the first start: the orbit on the branch between the two points
        on_branch = None  # the test's zero on the branch (the secant search), where found
        for how in starts:
            x0 = self._location_start(name, how, ua, ub, fraction)
            if x0 is None:
                failures.append(f"no start from the {how}")
                continue
            between = x0 if between is None else between
            on_branch = x0 if how == "secant search" else on_branch
            event, why, singular = self._solve_defining_system(name, x0, step)
            if singular and how != "chord":  # past the chord's start, the others reach the same
                failures.append(f"from the {how}: {why}")
                break
            if event is not None and self._shrunk(event.u, ua, ub):
                event, why = None, "its orbit shrank onto the equilibrium (the Hopf point the family passes)"
            if event is not None:
                event.data["started_from"] = how
                return event
            failures.append(f"from the {how}: {why}")
        event = self._located_beside(name, ua, ub, failures)
        if event is not None:
            return event
        crossed = name == "LPC" or (name == "NS" and _pair_crossed(before.spectrum, after.spectrum))
        if crossed and between is not None and not self._shrunk(between, ua, ub):
            # LPC: the tangent's parameter component changed sign, a fold whatever its system does (on
            # a canard its defining system is as ill-conditioned as the orbit's e^T sensitivity); NS:
            # a complex pair of multipliers crossed the unit circle, a torus whatever its system does
            at = (
                "the zero of its test on the branch"
                if on_branch is not None
                else "the orbit between its points"
            )
            self.dropped.append(f"{where} not located, kept at {at}: " + "; ".join(failures))
            return Event(name, between if on_branch is None else on_branch, False, {})
        self.dropped.append(f"{where} dropped: " + "; ".join(failures))
        return None

    def _crossing_confirmed(self, before: Point, after: Point) -> bool:
        """Whether ``sign det [G_u; (W c)^T]`` differs at the two points for one bordering row, the chord
        ``c`` between them (the engine's test borders each point with its own tangent; where the
        family turns sharply or ``G_u`` is ill-conditioned, rounding can flip that sign alone)."""
        ua, ub = self.on_current(before), self.on_current(after)
        row = self.weights() * (ub - ua)
        signs = [determinant_sign(self.bordered_jacobian(u, row), **self.lu_options) for u in (ua, ub)]
        return bool(signs[0] * signs[1] < 0)

    def _shrunk(self, u: np.ndarray, *others: np.ndarray) -> bool:
        """Whether orbit ``u`` is under :data:`SHRUNK` times the size of each of ``others``."""
        return bool(self.ranges(u).max() < SHRUNK * min(self.ranges(x).max() for x in others))

    def _location_start(self, name: str, how: str, ua: np.ndarray, ub: np.ndarray, fraction: float):
        """The orbit Newton on the defining system starts from (``None`` if there is none)."""
        if how.startswith("point"):
            return ub if how == "point after" else ua
        if how == "secant search a step earlier":
            if len(self._recent) < 3:
                return None
            mesh, u = self._recent[0]
            ua, ub = (u if mesh is self.mesh else self._onto_mesh(u, mesh)), ua
        row = self.weights() * (ub - ua)
        if how == "chord":
            x0 = ua + fraction * (ub - ua)
            with suppress(ConvergenceError):  # onto the branch (else from the chord itself)
                x0 = self.correct(x0, row, "orbit between the detection's points")
            return x0
        found = locate_on_branch(self, lambda u: self._test(name, u, row), ua, ub)
        return None if found is None else found[0]

    def _test(self, name: str, u: np.ndarray, row: np.ndarray) -> float:
        """Test ``name`` at a solution ``u``, the tangent oriented along ``row``."""
        J = self.bordered_jacobian(u, row)
        if name == "BPC":
            return determinant_sign(J)
        try:
            t = solve_sparse(J, unit(self.layout.size, -1), **self.lu_options)
        except (RuntimeError, ValueError):
            return np.nan
        return (
            float(t[self.parameter_index]) if name == "LPC" else self.test_functions(self.point(u), t)[name]
        )

    def _solve_defining_system(
        self, name: str, x0: np.ndarray, step: float
    ) -> tuple[Event | None, str, bool]:
        """Newton on the defining system of ``name`` from ``x0``: the event, or why there is none, and
        whether the system is singular at its solution."""
        lay, w = self.layout, self.weights()
        system = self.defining_system(name)
        try:
            z = system.locate(x0, self.mesh, self.model.parameter_vector(self.params), self.reference)
        except ConvergenceError as exc:
            return None, str(exc), isinstance(exc, SingularSolutionError)
        x, aux = z[: lay.size], z[system.aux]
        distance = float(np.sqrt(np.sum(w * (x - x0) ** 2)))
        if distance > 2 * step:
            at = f"{self.parameters[0]} = {self.natural(x):.10g}"
            return None, f"its system converged {distance / step:.3g} steps away (at {at})", False
        data: dict = {}
        if name == "NS":
            theta = folded_angle(float(aux[-1]))
            if np.sin(theta) < ANGLE_TOL:  # the trivial multiplier (or a fold's, a flip's) solves it too
                return None, f"its system converged to the multiplier {np.cos(theta):+.0f}", False
            mu = self.multipliers(x)
            pair = np.argsort(np.abs(np.abs(mu - np.exp(1j * theta)) * np.abs(mu - np.exp(-1j * theta))))[:2]
            if np.min(np.abs(np.delete(mu, pair) - 1.0), initial=np.inf) > TRIVIAL_TOL:
                return (
                    None,
                    (
                        f"no multiplier but the pair exp(+-{theta:.4g} i) is near 1: the pair is the trivial "
                        "multiplier's, split by the discretisation (a fold nearby)"
                    ),
                    False,
                )
            data = {"angle": theta, "k": float(np.cos(theta))}
        refined = self._refined_location(name, z)
        if refined is None and self.mesh_tol is not None:
            error = float(np.max(self.interval_errors(x)))
            if error > UNRESOLVED * self.mesh_tol:
                why = f"its orbit is not resolved on this mesh (error {error:.2g}) nor located on a finer one"
                return None, why, False
        return *self._event(name, x, data, refined), False

    def _located_before(self, name: str, lam: float, period: float) -> bool:
        """Whether ``name`` was located before at this (internal) parameter and period, to 1e-6."""
        return any(
            kind == name and abs(lam - a) < 1e-6 * (1 + abs(lam)) and abs(period - T) < 1e-6 * period
            for kind, a, T in self._located
        )

    def _located_beside(self, name: str, ua: np.ndarray, ub: np.ndarray, failures: list[str]) -> Event | None:
        """The last start: ``name`` located on the finer mesh adapted to each of the branch's own
        (resolved) orbits ``ua``, ``ub`` in turn (:meth:`_located_on_finer_mesh`), between them in
        period and not located before; its only location, so without an error estimate. Why each
        start failed is added to ``failures``."""
        bracket = sorted(float(u[self.layout.period]) for u in (ua, ub))
        for how, x in (("point before", ua), ("point after", ub)):
            found = self._located_on_finer_mesh(name, x, self._refined_mesh(x), (None,))
            if found is None:
                failures.append(f"from the {how} on a finer mesh: no convergence")
                continue
            mesh, orbit, _ = found
            with self.on_mesh(mesh):
                lam, period = float(orbit[self.parameter_index]), float(orbit[self.layout.period])
            if not bracket[0] <= period <= bracket[1]:
                failures.append(f"from the {how} on a finer mesh: a point outside the step, T = {period:.8g}")
            elif self._located_before(name, lam, period):
                failures.append(f"from the {how} on a finer mesh: the {name} located before")
            else:
                self._located.append((name, lam, period))
                data = {"started_from": f"{how} on a finer mesh", "refined": (mesh, orbit, np.nan)}
                return Event(name, x, True, data)
        return None

    def _event(self, name: str, x: np.ndarray, data: dict, refined) -> tuple[Event | None, str]:
        """The located point ``x`` of ``name`` as an event (with its location on a refined mesh, if any),
        or why not: the same point located before (on another mesh, moved by its discretisation error)."""
        lam, T = x[self.parameter_index], x[self.layout.period]
        if self._located_before(name, lam, T):
            return None, f"the {name} located before at {self.parameters[0]} = {self.natural(x):.10g} again"
        if refined is not None:
            data["refined"] = refined
            if name == "BPC" and self.is_vertical():
                self.vertical_bpc = x
                data["vertical"] = True
        self._located.append((name, lam, T))
        return Event(name, x, True, data), ""

    # --- branch points of cycles ---------------------------------------------------------------
    def _locate_crossing(self, ua: np.ndarray, ub: np.ndarray) -> Event | None:
        """The BPC between the solutions ``ua`` and ``ub`` (on the current mesh): the zero on the
        branch of :meth:`_crossing_test` (as AUTO-07p locates its branch points of cycles, by the
        secant on a test function along the branch), located again on the mesh with twice the
        intervals for its error; dropped (``None``, noted in :attr:`dropped`) where the search fails,
        the orbit has shrunk onto the equilibrium, or the point was located before."""
        where = f"BPC detected at {self.parameters[0]} = {self.natural(ua):.10g} dropped"
        x = self._crossing_between(ua, ub)
        if x is None:
            self.dropped.append(f"{where}: the test's zero was not found on the branch")
            return None
        if self._shrunk(x, ua, ub):
            self.dropped.append(
                f"{where}: its orbit shrank onto the equilibrium (the Hopf point the family passes)"
            )
            return None
        event, why = self._event("BPC", x, {}, self._refined_crossing(x, ua, ub))
        if event is None:
            self.dropped.append(f"{where}: {why}")
        return event

    def _crossing_between(self, ua: np.ndarray, ub: np.ndarray) -> np.ndarray | None:
        """The zero of :meth:`_crossing_test` on the branch between ``ua`` and ``ub``, or None."""
        row = self.weights() * (ub - ua)
        try:
            found = locate_on_branch(self, self._crossing_test(ua, row), ua, ub, bracket_tol=CROSSING_BRACKET)
        except (ConvergenceError, RuntimeError, ValueError):
            return None
        return found[0] if found is not None and found[1] and self._crosses(found[0], row) else None

    def _crossing_test(self, u: np.ndarray, row: np.ndarray):
        """``g(x) = det J(x) / |det J(u)|``, ``J = [G_u; row^T]`` bordered with a fixed row: smooth along
        the branch, vanishing where branches of cycles cross (and, for this row only, where the
        branch's tangent is normal to it: :meth:`_crosses` tells the two apart)."""
        _, scale = log_determinant(self.bordered_jacobian(u, row), **self.lu_options)

        def test(x: np.ndarray) -> float:
            sign, log_abs = log_determinant(self.bordered_jacobian(x, row), **self.lu_options)
            return sign * float(np.exp(min(log_abs - scale, 700.0)))

        return test

    def _crosses(self, x: np.ndarray, row: np.ndarray) -> bool:
        """Whether ``G_u`` loses rank at the zero ``x`` of the test bordered with ``row``: there, the
        null vector of ``G_u`` found with a random bordering is not normal to ``row`` (where it is,
        ``G_u`` has rank ``n`` and only the bordering made the matrix singular)."""
        random_row = np.random.default_rng(0).uniform(0.5, 1.5, self.layout.size)
        try:
            t = solve_sparse(self.bordered_jacobian(x, random_row), unit(self.layout.size, -1))
        except (RuntimeError, ValueError):
            return True  # singular with any bordering: rank lost
        return bool(abs(row @ t) > CROSSING_COSINE * np.linalg.norm(row) * np.linalg.norm(t))

    def _refined_crossing(self, x: np.ndarray, ua: np.ndarray, ub: np.ndarray):
        """The BPC at ``x`` located again, between ``ua`` and ``ub`` put on the mesh adapted to ``x``
        with twice the intervals: ``(mesh, orbit, |change of the parameter|)`` as
        :meth:`_refined_location`, None without ``mesh_tol`` or where it is not found there (nor within
        the bracket, widened by its length, at the period within :data:`REFINED_REACH`)."""
        refined = self._refined_mesh(x)
        if refined is None:
            return None
        (mesh, profile), old, lam, period = refined, self.mesh, self.natural(x), float(x[self.layout.period])
        lo, hi = sorted(self.natural(u) for u in (ua, ub))
        with self.on_mesh(mesh):
            self.reference = profile.copy()
            ends = [self._onto_mesh(u, old) for u in (ua, ub)]
            row = self.weights() * (ends[1] - ends[0])
            try:
                ends = [self.correct(u, row, "orbit beside a branch point of cycles") for u in ends]
            except ConvergenceError:
                return None
            orbit = self._crossing_between(*ends)
            if orbit is None or not self._same_orbit(period, orbit):
                return None
            at = self.natural(orbit)
            if not lo - (hi - lo) <= at <= hi + (hi - lo):  # the search left the bracket
                return None
        return mesh, orbit, abs(at - lam)

    # --- starts --------------------------------------------------------------------------------
    @classmethod
    def from_hopf(
        cls,
        model: Model,
        params: Mapping[str, float] | None,
        param_name: str,
        state: Sequence[float],
        eigvec: Sequence[complex],
        omega: float,
        amplitude: float,
        ntst: int = 40,
        ncol: int = 4,
        adapt_every: int = 3,
        scale: str = "linear",
    ) -> PeriodicProblem:
        """The orbit family born at a Hopf point, started at a small ``amplitude``.

        ``state`` is the equilibrium, ``eigvec`` the critical eigenvector ``q`` (``f_y q = i omega q``)
        and ``params[param_name]`` the Hopf value. The guess ``y(tau) = x0 + a Re(q e^(2 pi i tau))``
        (``|q| = 1``), ``T = 2 pi / omega`` is corrected with its projection on the eigen-orbit held
        fixed, ``phi . (u - guess) = 0`` with ``phi = [Re(q e^(2 pi i tau)), 0, 0]``; that holds the
        amplitude, not the parameter, so it also works when the family leaves the Hopf point
        vertically (a nearly degenerate Hopf point, as on the freeplay branches). ``start_direction``
        is ``phi``: the family is followed away from the Hopf point, amplitude growing.
        """
        q = np.asarray(eigvec, dtype=complex)
        if q.shape != (model.n_states,) or omega <= 0 or amplitude <= 0:
            raise InputError("from_hopf needs an eigenvector of the model's size, omega > 0, amplitude > 0")
        q = q / np.linalg.norm(q)
        mesh = Mesh.uniform(ntst, ncol)
        shape = np.real(q[None, :] * np.exp(2j * np.pi * mesh.nodes)[:, None])
        full = model.parameter_dict(model.parameter_vector(params))
        lam = to_internal(full[param_name], scale)
        probe = OrbitLayout(model.n_states, ntst, ncol, len(model.params))
        guess = probe.pack(np.asarray(state, float)[None, :] + amplitude * shape, 2 * np.pi / omega, lam)
        problem = cls(model, param_name, full, mesh, guess, adapt_every, scale)
        direction = probe.pack(shape, 0.0, 0.0)
        problem.start = problem.correct(
            guess, problem.weights() * direction, "first orbit from the Hopf point"
        )
        problem.reference = problem.layout.profile_of(problem.start).copy()
        problem.start_direction = direction
        return problem

    @classmethod
    def from_orbit(
        cls,
        model: Model,
        params: Mapping[str, float] | None,
        param_name: str,
        t: Sequence[float],
        y: np.ndarray,
        ntst: int = 100,
        ncol: int = 4,
        adapt_every: int = 3,
        adaptations: int = 3,
        scale: str = "linear",
        mesh_tol: float | None = None,
    ) -> PeriodicProblem:
        """An orbit from samples ``t`` (``(M,)``), ``y`` (``(M, n)``) over one period, e.g. a simulation.

        ``T = t[-1] - t[0]``; the samples are interpolated by a periodic cubic spline onto the
        collocation nodes, corrected at fixed parameter, and the mesh adapted ``adaptations`` times
        (each followed by a correction; with ``mesh_tol`` also its size). Saved orbits restart the same way.
        """
        from scipy.interpolate import CubicSpline

        t = np.asarray(t, dtype=float)
        y = np.array(y, dtype=float)
        if t.ndim != 1 or y.shape != (t.size, model.n_states) or t.size < 4 or t[-1] <= t[0]:
            raise InputError("from_orbit needs increasing times t (M,) and states y (M, n) over one period")
        y[-1] = y[0]
        spline = CubicSpline((t - t[0]) / (t[-1] - t[0]), y, bc_type="periodic")
        mesh = Mesh.uniform(ntst, ncol)
        full = model.parameter_dict(model.parameter_vector(params))
        probe = OrbitLayout(model.n_states, ntst, ncol, len(model.params))
        guess = probe.pack(spline(mesh.nodes), t[-1] - t[0], to_internal(full[param_name], scale))
        problem = cls(model, param_name, full, mesh, guess, adapt_every, scale)
        problem.mesh_tol = mesh_tol
        row = problem.fix_parameter()
        u = problem.correct(guess, row, "periodic orbit from samples")
        for _ in range(adaptations):
            u = problem.remesh(u)
            row = problem.fix_parameter()
            u = problem.correct(u, row, "periodic orbit on the adapted mesh")
        problem.reference = problem.layout.profile_of(u).copy()
        problem.start, problem.start_mesh = u, problem.mesh
        return problem


def _pair_crossed(before: np.ndarray, after: np.ndarray) -> bool:
    """Whether the number of complex multipliers outside the unit circle (the trivial one left out)
    differs by two between two orbits' spectra: a pair crossed it, a torus bifurcation between them."""

    def outside(mu: np.ndarray) -> int:
        mu = np.delete(mu, trivial_index(mu))
        return int(np.sum((mu.imag != 0) & (np.abs(mu) > 1.0)))

    return abs(outside(before) - outside(after)) == 2


def _on_scale(model: Model, param: str, scale: str) -> Model:
    """``model`` with ``param``'s slot of ``p`` read as ``q`` on ``scale`` (itself when linear)."""
    if scale == "linear":
        return model

    def rhs(y: ca.SX, p: Mapping[str, ca.SX]):
        return model.rhs(y, {**p, param: natural_expression(p[param], scale)})

    return Model(model.name, model.states, model.params, rhs, model.description, model.units)
