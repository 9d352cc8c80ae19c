"""Homoclinic orbits approximated by long-period orbits: continuation at a fixed large period.

A family approaching a homoclinic orbit ends at HOM where its period blows up
(:func:`~flutter_casadi.periodic.families.continue_orbits`). The HOM orbit, a periodic orbit of
large period ``T``, is then followed in two parameters with ``T`` held fixed: the standard
approximation of the homoclinic curve in the plane of the two parameters (AUTO's fixed-period
continuation, as in its demos ahead of HomCont). The error in the first parameter is of order
``exp(-rho T)``, ``rho`` set by the saddle's leading eigenvalues, and it varies along the curve (it
grows where the approach to the saddle slows). It is estimated at every point as the families' HOM
test measures it, by the drift of the parameters while the period doubles: the distance

    e = |s|,  (q1, q2)(T') = (q1, q2)(T) + s n,  T' <= T / 2,

from the point to the orbit of period ``T'`` (the companion) on the line through it along the
curve's unit normal ``n`` in the plane, corrected beside each point of the curve. Off the curve's
turning points this is the families' drift in ``q1`` at a fixed ``q2`` times the sine of the
curve's angle with the ``q1`` axis; at a turning point in ``q2`` that drift has no bound, the
distance does. For an error ``C exp(-rho T)`` and ``exp(-rho T / 2) <= 1 / 2``, ``e`` bounds the
error at ``T``. The curve starts at twice the HOM point's period (the HOM orbit its first
companion, along ``q1``); where ``e`` exceeds the tolerance
(:data:`~flutter_casadi.periodic.problem.HOM_TOL`, relative to ``q1``, the families' own), the
period is doubled again: the orbit is followed along its family on that normal line to twice its
period, and the curve goes on from there, its meshes adapted to ``mesh_tol``. The curve's accuracy
is so a tolerance, not the start's period. Its user points (UZ) are corrected again at their values
on meshes graded to them, once the curve is traced.
:class:`FixedPeriodProblem` is the collocation problem of
:class:`~flutter_casadi.periodic.problem.PeriodicProblem` with the period a datum and the second
parameter in the period's slot of the unknowns, so that meshes, remeshing, Floquet multipliers and
the engine are the same.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cached_property

import casadi as ca
import numpy as np

from ..core import interrupt
from ..core.branch import Branch, Point, SpecialPoint
from ..core.continuation import Settings, continue_branch
from ..core.curves import CurvePlane, continue_curve
from ..core.problem import Event
from ..core.sparse import unit
from ..errors import InputError, ToleranceError
from ..model.ode import Model
from .collocation.mesh import Mesh
from .problem import HOM_TOL, PeriodicProblem

LINE = ("line_s", "line_q1", "line_q2", "line_n1", "line_n2")  # parameters of the normal lines (below)
LONGEST = 64.0  # the period may grow to this many times the first orbit's (six doublings)
COMPANION_STEPS = (1, 2, 4, 8)  # the companion moved to the next point in so many steps, in turn
UNKNOWN = float("nan")  # the error estimate where the companion orbit could not be corrected
# the family followed to twice the period at a fixed second parameter: steps in log T (the period is
# weighted by 1 / T), ln 2 in some ten steps
LENGTHENING = Settings(ds=0.02, ds_max=0.1, max_steps=400, corrector="newton", locate_events=False)


class FixedPeriodProblem(PeriodicProblem):
    """Orbits of a fixed period in the two parameters ``free = (param, second)``.

    ``u = [profile, second, param]`` (the second parameter sits where
    :class:`PeriodicProblem` keeps ``T``); ``u_orbit`` is a first orbit in the periodic layout
    ``[profile, T, param]`` on ``mesh``, whose ``T`` becomes the fixed period; the other parameters
    (and ``second``'s first value) are ``params``. With ``hom_tol`` (relative), an accepted orbit
    whose :meth:`distance_to_homoclinic` exceeds it is taken to a longer period
    (:meth:`meeting_tolerance`); None: the period stays fixed and is not checked. ``mesh_tol``: the
    collocation error the meshes are adapted to. ``normal`` is the unit normal of the curve in the
    plane at the last accepted point, along which its error is measured and its period doubled.
    """

    kind = "periodic"
    test_names = ()  # cycle bifurcations are located on the one-parameter families
    uses_determinant = False
    adapt_on_miss = True  # its points' parameters are the homoclinic curve: each on a mesh meeting mesh_tol

    def __init__(
        self,
        model: Model,
        free: Sequence[str],
        params: Mapping[str, float] | None,
        mesh: Mesh,
        u_orbit: np.ndarray,
        adapt_every: int = 3,
        hom_tol: float | None = HOM_TOL,
        mesh_tol: float | None = None,
    ):
        param, second = free
        super().__init__(model, param, params, mesh, u_orbit, adapt_every)
        lay = self.layout
        self.second = second
        self.second_slot = model.check_param(second)
        self.period_value = self.start_period = float(u_orbit[lay.period])
        self.parameters = [param, second]
        self.max_period = None
        self.hom_tol, self.mesh_tol = hom_tol, mesh_tol
        self.lengthened: list[str] = []  # where the period was doubled (notes of the curve)
        self.companion: tuple[PeriodicProblem, np.ndarray] | None = None  # at most half the period
        self.first_period = self.period_value  # the period doublings are bounded by
        self.unmet: str | None = None  # why the tolerance can no longer be met (the curve ends)
        self.start_companion: tuple | None = None  # the companion at the start, as :func:`_kept`
        self.normal = self.start_normal = np.array([1.0, 0.0])  # at the start: along q1, the family's
        self.marks: frozenset[float] = frozenset()  # values of q2 labelled UZ (their companions are kept)
        self.companions_at: dict[tuple[float, float], tuple] = {}  # at a UZ's (q1, q2): _kept, normal
        u = np.array(u_orbit, float)
        u[lay.period] = self.params[second]
        self.start = u
        for derived in ("residual", "jacobian", "evaluators"):  # the periodic problem's, if built
            self.__dict__.pop(derived, None)

    @cached_property
    def line_model(self) -> Model:
        """The model with ``(q1, q2) = (line_q1, line_q2) + line_s (line_n1, line_n2)``: its parameter
        ``line_s`` moves along the line through ``(line_q1, line_q2)`` in the direction ``line_n``."""
        model, (q1, q2) = self.model, self.parameters
        if set(LINE) & set(model.params):
            raise InputError(f"model {model.name!r}: the parameter names {', '.join(LINE)} are reserved")
        s, c1, c2, n1, n2 = LINE

        def rhs(y: ca.SX, p: Mapping[str, ca.SX]):
            return model.rhs(y, {**p, q1: p[c1] + p[s] * p[n1], q2: p[c2] + p[s] * p[n2]})

        params = {**model.params, **dict.fromkeys(LINE, 0.0), LINE[3]: 1.0}
        return Model(model.name, model.states, params, rhs, model.description, model.units)

    # symbolic (IPOPT, second derivatives): the collocation system's residual with T a datum, built on
    # first use for the current mesh size (dropped with it, as the periodic problem's are)
    @cached_property
    def residual(self) -> ca.Function:
        lay = self.layout
        um, dm = ca.MX.sym("u", lay.size), ca.MX.sym("data", lay.data_size + 1)
        return ca.Function("fixed_period", [um, dm], [self.system.residual(*self._mapped(um, dm))])

    @cached_property
    def jacobian(self) -> ca.Function:
        um, dm = ca.MX.sym("u", self.layout.size), ca.MX.sym("data", self.layout.data_size + 1)
        return ca.Function("G_u", [um, dm], [ca.jacobian(self.residual(um, dm), um)])

    @cached_property
    def evaluators(self):
        """``G`` and ``G_u`` from the collocation system's numeric kernels: the periodic ones at the
        mapped ``(u, data)``, the period's column replaced by the second parameter's."""
        numeric = self.system.numeric
        return (
            lambda u, data: numeric.residual(*self._mapped(u, data)),
            lambda u, data: (self._with_second_column(numeric.jacobian(*self._mapped(u, data))[0], u, data),),
        )

    def bordered_jacobian(self, u: np.ndarray, row: np.ndarray):
        """``[G_u; row^T]`` on the collocation system's bordered pattern (condensed by intervals)."""
        bordered = self.system.numeric.bordered_jacobian(*self.periodic_pair(u), row)
        return self._with_second_column(bordered, u, self.data())

    def _with_second_column(self, J, u: np.ndarray, data: np.ndarray):
        """``J`` (the periodic Jacobian, plain or bordered) with its ``T`` column's collocation entries
        (the first ``N n m`` of the column, in row order) replaced by ``dG/d second``, in place."""
        P, rows = self.layout.period, self.layout.ntst * self.layout.n_states * self.layout.ncol
        start = J.indptr[P]
        J.data[start : start + rows] = self.system.numeric.parameter_column(
            *self._mapped(u, data), self.second_slot
        )
        return J

    def _mapped(self, u, data):
        """The periodic problem's ``(u, data)``: ``T`` from the data, ``second`` into the parameters."""
        lay = self.layout
        k = lay.params_block.start + self.second_slot
        if isinstance(u, np.ndarray):
            uu, dd = u.copy(), np.array(data[:-1], float)
            uu[lay.period], dd[k] = data[-1], u[lay.period]
            return uu, dd
        uu = ca.vertcat(u[: lay.period], data[-1], u[lay.parameter])
        dd = ca.vertcat(data[:k], u[lay.period], data[k + 1 : lay.data_size])
        return uu, dd

    def weights(self) -> np.ndarray:
        """The periodic problem's, with the second parameter (in the period's slot, which the
        periodic problem weights by ``1 / T^2``) weighted by 1, as the first (read-only)."""
        base = super().weights()
        cached, w = self.__dict__.get("_plane_weights", (None, None))
        if cached is not base:
            w = base.copy()
            w[self.layout.period] = 1.0
            w.flags.writeable = False
            self._plane_weights = (base, w)
        return w

    def inadmissible(self, u: np.ndarray) -> str | None:
        """None: the period is a positive datum (the periodic problem's check would read the second
        parameter, in its slot, as the period)."""
        return None

    @property
    def parameter_indices(self) -> tuple[int, ...]:
        return (self.layout.parameter, self.layout.period)

    def unknown_name(self, index: int) -> str:
        return self.second if index == self.layout.period else super().unknown_name(index)

    def data(self) -> np.ndarray:
        return np.append(super().data(), self.period_value)

    def periodic_pair(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The periodic system's ``(u, data)``: ``T`` from the data, ``second`` into the parameters."""
        return self._mapped(u, self.data())

    def natural_parameters(self, u: np.ndarray) -> np.ndarray:
        return self.model.parameter_vector(
            {**self.params, self.second: float(u[self.layout.period]), self.parameters[0]: self.natural(u)}
        )

    def orbit_data(self, u: np.ndarray) -> dict:
        d = super().orbit_data(u)
        d["period"] = self.period_value
        return d

    def special_point(self, event: Event, index: int) -> SpecialPoint:
        sp = super().special_point(event, index)
        sp.params[self.second] = float(event.u[self.layout.period])
        return sp

    def restart(self) -> None:
        super().restart()
        self.period_value, self.unmet, self.normal = self.start_period, None, self.start_normal
        if self.start_companion is not None:
            self.companion = _restored(self.start_companion)

    def distance_to_homoclinic(self, u: np.ndarray) -> float:
        """``|s|``: the distance from ``u``'s parameters to the companion orbit's (of at most half the
        period, on the line through them along :attr:`normal`, moved there from the last one,
        :meth:`_move_companion`, else made anew, :meth:`_halved`), the estimate of the curve's error
        (the module's docstring); NaN where both fail (or there is no companion)."""
        if self.companion is None:
            return UNKNOWN
        here = self._plane_point(u)
        if not self._move_companion(here):
            halved = self._halved(u)
            if halved is None:
                return UNKNOWN
            self.companion = halved
        family, orbit = self.companion
        if here[1] in self.marks:
            self.companions_at[tuple(here)] = (_kept(self.companion), self.normal.copy())
        return abs(float(orbit[family.parameter_index]))

    def _plane_point(self, u: np.ndarray) -> np.ndarray:
        """``(q1, q2)`` of ``u``."""
        return np.array([u[self.layout.parameter], u[self.layout.period]], float)

    def _move_companion(self, here: np.ndarray) -> bool:
        """The companion orbit corrected on the line through ``here`` along :attr:`normal`, on a mesh
        graded to it: in one step, else in 2, 4 or 8 steps of the line (its point and its direction
        interpolated); False (the companion left as it was) if none converges."""
        family, orbit = self.companion
        line = _line_of(family)
        if np.array_equal(line, np.concatenate([here, self.normal])):
            return True
        kept, params = (family.mesh, family.reference), dict(family.params)
        period = float(orbit[family.layout.period])
        for pieces in COMPANION_STEPS:
            moved = orbit
            for step in range(1, pieces + 1):
                w, k = step / pieces, family.parameter_index  # (moved is on the family's mesh)
                was = _on_line(family, float(moved[k]))
                normal = (1 - w) * line[2:] + w * self.normal
                _set_line(family, (1 - w) * line[:2] + w * here, normal / np.linalg.norm(normal))
                guess = np.array(moved, float)
                guess[k] = (was - _line_of(family)[:2]) @ _line_of(family)[2:]
                moved = family.orbit_at(guess, "period", period)
                if moved is None:
                    break
            if moved is not None:
                self.companion = (family, moved)
                return True
            (family.mesh, family.reference), family.params = kept, dict(params)
        return False

    def _halved(self, u: np.ndarray) -> tuple[PeriodicProblem, np.ndarray] | None:
        """A new companion where the last one cannot be moved: the orbit of half the period on the
        normal line through ``u``, followed down its family from ``u`` to that period; None if the
        family does not reach it."""
        family, end, _ = self._followed_past(u, 0.5 * self.period_value)
        if end is None:
            return None
        shorter = family.orbit_at(end, "period", family.min_period)  # graded
        return None if shorter is None else (family, shorter)

    def meeting_tolerance(self, u: np.ndarray) -> np.ndarray:
        """Orbit ``u`` if its :meth:`distance_to_homoclinic` meets ``hom_tol`` (or cannot be
        estimated); else the orbit on its normal line at twice the period (then four times,
        ...), the orbit before each doubling its companion, on the mesh it was reached on (the
        problem's period and mesh switched to it). Without a companion, ``u`` is doubled once first.
        Where the period would pass :data:`LONGEST` times the start's, or the family does not reach
        it, ``u`` itself, and ``unmet`` says why (the curve ends before it, :meth:`accept`)."""
        if self.hom_tol is None:
            return u
        if self.companion is None:
            u = self._doubled(u)
        while self.unmet is None:
            error = self.distance_to_homoclinic(u)
            if not error > self.hom_tol * (1 + abs(u[self.layout.parameter])):
                return u
            if 2.0 * self.period_value > LONGEST * self.first_period:
                self.unmet = (
                    f"the homoclinic error {error:.2g} is above the tolerance at period "
                    f"{self.period_value:.6g}, and a longer period would pass {LONGEST:g} times the "
                    f"first ({self.first_period:.6g})"
                )
                return u
            u = self._doubled(u)
        return u

    def _line_family(self, u: np.ndarray) -> tuple[PeriodicProblem, np.ndarray]:
        """The one-parameter family (in ``line_s``) on the line through ``u``'s parameters along
        :attr:`normal`, and its orbit ``u`` (``line_s = 0``), in the periodic layout on the current
        mesh."""
        lay = self.layout
        orbit = np.array(u, float)
        orbit[lay.period], orbit[lay.parameter] = self.period_value, 0.0
        family = PeriodicProblem(self.line_model, LINE[0], self.params, self.mesh, orbit, self.adapt_every)
        _set_line(family, self._plane_point(u), self.normal)
        family.test_names, family.mesh_tol = (), self.mesh_tol
        return family, orbit

    def _followed_past(
        self, u: np.ndarray, period: float
    ) -> tuple[PeriodicProblem, np.ndarray | None, Branch]:
        """The family on the normal line through ``u`` followed from ``u`` in its period, up or down to
        just past ``period``: ``(family, the first orbit past it or None, the branch)``."""
        family, orbit = self._line_family(u)
        longer = period > self.period_value
        family.max_period, family.min_period = (period, None) if longer else (None, period)
        direction = unit(orbit.size, family.layout.period) * (1.0 if longer else -1.0)
        branch = continue_branch(family, orbit, direction, LENGTHENING)
        interrupt.check()
        return family, family.blown_up if longer else family.shortened, branch

    def _doubled(self, u: np.ndarray) -> np.ndarray:
        """The orbit on the normal line through ``u`` at (just past) twice its period, followed along
        that family from ``u`` and graded; ``u`` becomes the companion, the problem's mesh and period
        are set to the new orbit. If the family stops first, ``u``, and ``unmet`` says so."""
        family, end, branch = self._followed_past(u, 2.0 * self.period_value)
        where = f"{self.second} = {u[self.layout.period]:.10g}"
        if end is None:
            self.unmet = (
                f"the period {self.period_value:.6g} at {where} not doubled for the homoclinic tolerance "
                f"(its family stopped first: {branch.stop_reason})"
            )
            return u
        mesh, reference = family.mesh, family.reference
        longer = family.orbit_at(end, "period", float(end[family.layout.period]))  # graded: meshes lag
        if longer is None:  # (its own mesh's error is measured with it)
            longer, family.mesh, family.reference = end, mesh, reference
        self.companion, there = self._line_family(u), _on_line(family, float(longer[family.parameter_index]))
        self.mesh, self.period_value = family.mesh, float(longer[family.layout.period])
        longer[self.layout.parameter], longer[self.layout.period] = there
        self.reference = self.layout.profile_of(longer).copy()
        self.lengthened.append(f"period {self.period_value:.6g} from {where}")
        return longer

    def accept(self, u: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The periodic problem's acceptance (phase reference, mesh), then the period doubled where
        the orbit misses ``hom_tol`` (:meth:`meeting_tolerance`), the tangent carried onto it; a
        :class:`~flutter_casadi.errors.ToleranceError` (the branch ends before the point) where it
        cannot be met."""
        u, tangent = super().accept(u, tangent)
        lay, mesh = self.layout, self.mesh
        along = np.array([tangent[lay.parameter], tangent[lay.period]], float)
        if np.linalg.norm(along) > 0:  # the normal, oriented as the last one (its lines move smoothly)
            normal = np.array([-along[1], along[0]]) / np.linalg.norm(along)
            self.normal = normal if normal @ self.normal >= 0 else -normal
        longer = self.meeting_tolerance(u)
        if self.unmet is not None and self.steps > 1:  # (the start is kept: the curve ends after it)
            raise ToleranceError(self.unmet)
        if longer is u:
            return u, tangent
        return self._on_new_mesh(longer, self._onto_mesh(tangent, mesh))

    def point(self, u: np.ndarray) -> Point:
        p = super().point(u)
        p.values["period"] = self.period_value
        p.values[self.second] = float(u[self.layout.period])
        p.info["homoclinic_error"] = self.distance_to_homoclinic(u)
        return p

    @classmethod
    def from_orbit_point(
        cls, problem: PeriodicProblem, point: Point, second: str, hom_tol: float | None = HOM_TOL
    ) -> FixedPeriodProblem:
        """The fixed-period problem through a computed orbit ``point`` of ``problem`` (its HOM point, say)."""
        mesh = Mesh(point.info["mesh"], point.info["ncol"])
        param = problem.parameters[0]
        params = {**problem.params, param: float(point.values[param])}
        return cls(problem.model, (param, second), params, mesh, point.u, problem.adapt_every, hom_tol,
                   problem.mesh_tol)  # fmt: skip


def homoclinic_curve(
    problem: FixedPeriodProblem, plane: CurvePlane, settings: Settings | None = None, progress: bool = False
) -> Branch:
    """The homoclinic curve in ``plane`` traced by the fixed-period ``problem`` from its start orbit
    (:func:`~flutter_casadi.periodic.curves.cycle_bifurcation_curve` builds it for a HOM point).

    The long-period orbit is followed at fixed period ``T`` in both of the plane's parameters
    ``(q1, q2)``, both ways until the curve leaves a range or the corrector fails. With
    ``problem.hom_tol``, from twice the start orbit's period (the start orbit its first companion),
    doubled again wherever the estimated error in ``q1`` exceeds the tolerance (the module's
    docstring). The curve's kind is ``HOM``; its points carry ``q1``, ``q2``,
    ``period``, ``max_NAME``/``min_NAME`` and ``info["homoclinic_error"]``; the plane's marks are
    labelled UZ; a note says where the period was doubled. Linear scales only.
    """
    if plane.scales != ("linear", "linear"):
        raise InputError("homoclinic curves are continued on linear scales only")
    problem.marks = frozenset(plane.marks)
    problem.start = problem.meeting_tolerance(problem.start)
    problem.start_mesh, problem.start_period = problem.mesh, problem.period_value
    if problem.companion is not None:
        problem.start_companion = _kept(problem.companion)
    indices = (problem.layout.parameter, problem.layout.period)
    label = "homoclinic curve" if progress else None
    curve = continue_curve(
        problem, problem.start, indices, plane, settings, corrector="newton", progress=label
    )
    curve.kind = "HOM"
    _grade_marks(problem, curve)
    if problem.lengthened:
        doubled = "; ".join(problem.lengthened)
        curve.notes.append(f"the period doubled for the homoclinic tolerance: {doubled}")
    return curve


def _grade_marks(problem: FixedPeriodProblem, curve: Branch) -> None:
    """Each UZ point of ``curve`` corrected again at its value of the second parameter on a mesh
    graded to it (:meth:`PeriodicProblem.orbit_at`), from its neighbour of the same period nearest in
    that parameter: a mark located in a step across a doubling of the period starts from the chord
    between orbits of two periods, on a mesh graded to neither, and Newton may settle on an orbit the
    mesh does not resolve. Its error is measured from the companion it was located with (a UZ point
    whose correction fails is kept as located)."""
    second, companion, normal = problem.second, problem.companion, problem.normal
    try:
        for k, sp in enumerate(curve.special):
            if sp.type != "UZ":
                continue
            i, mark = sp.index, curve.points[sp.index]
            q2, period = mark.values[second], mark.values["period"]
            near = [
                curve.points[j]
                for j in (i - 1, i + 1)
                if 0 <= j < curve.n_points and curve.points[j].values["period"] == period
            ]
            start = min(near or [mark], key=lambda p: abs(p.values[second] - q2))
            problem.mesh, problem.period_value = Mesh(start.info["mesh"], start.info["ncol"]), period
            problem.reference = problem.layout.profile_of(start.u).copy()
            u = problem.orbit_at(start.u, "period", q2)  # (the period's slot holds the second parameter)
            if u is None:
                continue
            problem.companion = None
            saved = problem.companions_at.get((mark.values[problem.parameters[0]], q2))
            if saved is not None:
                kept, problem.normal = saved
                problem.companion = _restored(kept)
            point = problem.point(u)
            point.arclength = mark.arclength
            curve.points[i] = point
            graded = problem.special_point(Event("UZ", u, True), i)
            graded.data["located"] = True
            curve.special[k] = graded
    finally:
        problem.companion, problem.normal = companion, normal


def _kept(companion: tuple[PeriodicProblem, np.ndarray]) -> tuple:
    """A companion ``(family, orbit)`` with the family's mesh, phase reference and line, to be
    :func:`_restored` after the family has moved on."""
    family, orbit = companion
    return family, family.mesh, family.reference.copy(), dict(family.params), orbit.copy()


def _restored(kept: tuple) -> tuple[PeriodicProblem, np.ndarray]:
    """The companion of :func:`_kept`, its family put back where it was."""
    family, mesh, reference, params, orbit = kept
    family.mesh, family.reference, family.params = mesh, reference.copy(), dict(params)
    return family, orbit


def _line_of(family: PeriodicProblem) -> np.ndarray:
    """``[c1, c2, n1, n2]``: the point and direction of a line family's line."""
    return np.array([family.params[name] for name in LINE[1:]], float)


def _set_line(family: PeriodicProblem, point: np.ndarray, direction: np.ndarray) -> None:
    """Put a line family on the line through ``point`` along the unit ``direction``."""
    for name, value in zip(LINE[1:], (*point, *direction), strict=True):
        family.params[name] = float(value)


def _on_line(family: PeriodicProblem, along: float) -> np.ndarray:
    """``(q1, q2)`` at ``line_s = along`` on a line family's line."""
    line = _line_of(family)
    return line[:2] + along * line[2:]
