"""Two-parameter curves of folds (LPC), period doublings (PD) and tori (NS) of cycles.

Free parameters ``q = (q1, q2)``, each on its own scale (:mod:`flutter_casadi.core.scales`), ``q1`` the
orbit family's own. The curve's unknowns are ``u = [y, T, q1, q2, aux]`` and its residual the
defining system of :mod:`flutter_casadi.periodic.defining_systems` with two free parameters (one
unknown more than equations): the orbit's collocation equations plus the eigenfunction of the
critical multiplier (``aux``: ``w`` for LPC, ``v`` for PD, ``(a, b, theta)`` for NS), normalised
against the previous point's eigenfunction (data).

The phase reference and the eigenfunction references move to the last accepted point in
:meth:`CycleBifurcationCurve.accept`; every ``adapt_every`` steps the mesh is equidistributed for
``y`` on the NTST its estimated error needs for ``mesh_tol`` and the profiles of ``u`` and of the
tangent are moved onto it (``adapt_every = 0``: the start's mesh throughout). Where the cycles
shrink onto the equilibrium (amplitude below ``shrink`` times the start's) the curve ends; on an LPC
curve that is a generalised-Hopf point, GH, extrapolated to zero amplitude. On NS curves the strong
resonances are the zeros of the tests of
:func:`~flutter_casadi.periodic.defining_systems.resonance_angles`, labelled R1 .. R4 (1:1 .. 1:4,
``k = cos theta`` through 1, -1, -1/2, 0), located by the engine's secant search; their absence
is stated in ``branch.notes`` with the range of ``k`` covered. On LPC and NS curves alike the
fold-torus points LPNS (multipliers 1, 1 and ``exp(+-i theta)``: there the two curves touch, and the
one that bounds a stable cycle changes) are the zeros of
:func:`~flutter_casadi.periodic.defining_systems.fold_torus_test`, located by the same search.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cached_property

import numpy as np

from ..core.branch import Branch, Point, SpecialPoint, Stop, StopReason
from ..core.continuation import Settings, arclength_system, locate_on_branch, tangent_at
from ..core.curves import CurvePlane, continue_curve
from ..core.newton import newton
from ..core.problem import ContinuationProblem, Event
from ..core.scales import check_scale, to_internal, to_natural
from ..core.sparse import unit
from ..errors import ConvergenceError, InputError
from ..model.ode import Model
from .collocation.floquet import floquet_multipliers
from .collocation.mesh import (
    MESH_TOL,
    Mesh,
    adapt_mesh,
    defect_errors,
    intervals_for,
    mesh_error,
    shifted,
)
from .defining_systems import (
    CycleBifurcationSystem,
    defining_system,
    fold_torus_test,
    folded_angle,
    resonance_angles,
    torus_pair,
)
from .homoclinic import FixedPeriodProblem, homoclinic_curve

CURVE_KINDS = ("LPC", "PD", "NS")
HOM_ADAPT_EVERY = 3  # a homoclinic curve's orbits grow long: its mesh adapted every few steps
RESONANCES = {"R1": "1:1", "R2": "1:2", "R3": "1:3", "R4": "1:4"}
ZIGZAG_STEPS = 3  # two CP labels this few points apart are one zigzag of the corrector (_drop_zigzags)


class CycleBifurcationCurve(ContinuationProblem):
    """The ``kind`` curve (LPC, PD or NS) in ``free = (q1, q2)`` through the located point ``x``
    (``[y, T, q1]`` on ``mesh``, the other parameters at ``params``)."""

    def __init__(
        self,
        model: Model,
        kind: str,
        free: Sequence[str],
        params: Mapping[str, float],
        scales: Sequence[str],
        mesh: Mesh,
        x: np.ndarray,
        adapt_every: int = 0,
        shrink: float = 0.02,
        mesh_tol: float | None = MESH_TOL,
    ):
        if kind not in CURVE_KINDS:
            raise InputError(f"no two-parameter curve of {kind!r} cycles (known: {', '.join(CURVE_KINDS)})")
        if len(free) != 2 or free[0] == free[1]:
            raise InputError(f"a two-parameter curve needs two different parameters, got {list(free)}")
        self.kind = kind
        self.test_names = {"NS": (*RESONANCES, "LPNS"), "LPC": ("CP", "LPNS")}.get(kind, ())
        self.model, self.scales = model, list(scales)
        self.params = model.parameter_dict(model.parameter_vector(params))
        for name, scale in zip(free, scales, strict=True):
            check_scale(name, scale, self.params[name])
        self.parameters, self.state_names = list(free), list(model.states)
        self.start_mesh, self.mesh_tol = mesh, mesh_tol
        self._use(mesh)
        lay = self.layout
        self.adapt_every, self.shrink, self.steps = adapt_every, shrink, 0
        self.dropped: list[str] = []  # LPNS zeros not taken, said in the curve's notes
        x = np.array(x, float)
        self.reference = lay.profile_of(x).copy()
        q = np.array([to_internal(self.params[p], s) for p, s in zip(free, scales, strict=True)])
        orbit_data = lay.pack_data(mesh, model.parameter_vector(self.params), self.reference)
        aux = self.defining.initial_aux(x, orbit_data)
        self.aux_reference = self.defining.references(aux)
        self.u0 = self._start(np.concatenate([x[: lay.parameter], q, aux]))
        self.aux_reference = self.aux_reference_start = self.defining.references(self.u0[self.defining.aux])
        self.amplitude0 = self._amplitude(self.u0)

    def _finish(self) -> None:
        """Sizes only: the defining system evaluates ``H`` and ``H_u`` (:attr:`evaluators`)."""
        self.n_unknowns, self.n_equations = self.defining.n_unknowns, self.defining.n_equations
        assert self.n_unknowns == self.n_equations + 1

    def _use(self, mesh: Mesh) -> None:
        """``mesh`` as the current mesh, with the defining system of its NTST (and so its layout)."""
        self.mesh = mesh
        defining = self._defining_for(mesh.ntst)
        if getattr(self, "defining", None) is defining:
            return
        self.defining, self.system = defining, defining.collocation
        self.layout, self.parameter_index = self.system.layout, self.system.layout.parameter
        self._finish()
        self.__dict__.pop("evaluators", None)

    def _defining_for(self, ntst: int) -> CycleBifurcationSystem:
        return defining_system(
            self.model, self.kind, tuple(self.parameters), tuple(self.scales), ntst, self.start_mesh.ncol
        )

    residual = property(lambda self: self.defining.residual)  # symbolic (IPOPT), built on first use
    jacobian = property(lambda self: self.defining.jacobian)

    @cached_property
    def evaluators(self):
        """``H`` and ``H_u`` in the Evaluator convention, from the defining system's numeric assembly."""
        return (lambda u, data: (self.defining.H(u, data),)), (lambda u, data: (self.defining.H_u(u, data),))

    def bordered_jacobian(self, u: np.ndarray, row: np.ndarray):
        """``[H_u; row^T]`` from the defining system's numeric assembly (condensed by intervals)."""
        numeric = self.defining.numeric
        if numeric is None:
            return super().bordered_jacobian(u, row)
        return numeric.bordered_jacobian(u, self.data(), row)

    def data(self) -> np.ndarray:
        params = self.model.parameter_vector(self.params)
        return np.concatenate([self.layout.pack_data(self.mesh, params, self.reference), self.aux_reference])

    def _orbit(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(x, data)`` of the one-parameter collocation system at ``u`` (natural parameters)."""
        lay, q = self.layout, self.natural(u)
        params = self.model.parameter_vector({**self.params, self.parameters[1]: q[1]})
        x = np.append(u[: lay.parameter], q[0])
        return x, lay.pack_data(self.mesh, params, self.reference)

    def _start(self, guess: np.ndarray) -> np.ndarray:
        """The curve's point at the given ``q2``: Newton on ``[H(u); u_q2 - q2] = 0``."""
        row = unit(self.n_unknowns, self.parameter_index + 1)
        return self._correct(guess, row, f"{self.kind} (start of the curve)")

    def _correct(self, guess: np.ndarray, row: np.ndarray, what: str) -> np.ndarray:
        """Newton on the engine's ``[H(u); row . (u - guess)] = 0`` from ``guess``."""
        return newton(arclength_system(self, row, guess), guess, 1e-10, 1e-10, 20, what).x

    # --- scales, names, weights ------------------------------------------------------------------
    def natural(self, u: np.ndarray) -> np.ndarray:
        i = self.parameter_index
        return np.array([to_natural(u[i + k], s) for k, s in enumerate(self.scales)])

    def report_value(self, index: int, value: float) -> float:
        k = index - self.parameter_index
        return to_natural(value, self.scales[k]) if k in (0, 1) else value

    def unknown_name(self, index: int) -> str:
        k = index - self.parameter_index
        if k in (0, 1):
            return self.parameters[k]
        return "period" if index == self.layout.period else f"u[{index}]"

    def weights(self) -> np.ndarray:
        """The orbit's weights (profile by its share of ``tau``), ``T``, ``q``; none on ``aux``."""
        tau = self.mesh.nodes
        share = 0.5 * (np.diff(tau, prepend=tau[0]) + np.diff(tau, append=tau[-1]))
        w = np.zeros(self.n_unknowns)
        w[: self.parameter_index + 2] = 1.0
        w[self.layout.profile] = np.repeat(share, self.layout.n_states)
        return w

    # --- steps -----------------------------------------------------------------------------------
    def size(self, u: np.ndarray) -> float:
        """0: a two-parameter curve is stepped at its own resolution (``ds_max``), not relative to the
        solution's size, and not ended by its growth."""
        return 0.0

    def _amplitude(self, u: np.ndarray) -> float:
        hi, lo = self.mesh.extrema(self.layout.profile_of(u))
        return float(np.max(hi - lo))

    def end_of_branch(self, u: np.ndarray) -> Stop | None:
        """The engine's stop hook: the cycles shrank onto the equilibrium (on an LPC curve at a
        generalised-Hopf point, a special point the curve ends at)."""
        if self._amplitude(u) < self.shrink * self.amplitude0:
            if self.kind == "LPC":
                return Stop(
                    StopReason.SPECIAL_POINT,
                    "the cycles shrank onto the equilibrium: a generalised-Hopf point",
                )
            return Stop(StopReason.COLLAPSED, "the cycles shrank onto the equilibrium")
        return None

    def restart(self) -> None:
        """Back to the start's mesh and references (before each half of the curve)."""
        self._use(self.start_mesh)
        self.steps = 0
        self.reference = self.layout.profile_of(self.u0).copy()
        self.aux_reference = self.aux_reference_start

    def accept(self, u: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """New references (phase, eigenfunction); the mesh adapted every ``adapt_every`` steps (adapting
        at every step where the orbit misses ``mesh_tol`` was tried: on the freeplay model the curve
        jumped back)."""
        self.steps += 1
        if self.adapt_every and self.steps % self.adapt_every == 0:
            u, tangent = self._adapt(u, tangent)
        self._references(u)
        return u, tangent

    def _references(self, u: np.ndarray) -> None:
        self.reference = self.layout.profile_of(u).copy()
        self.aux_reference = self.defining.references(u[self.defining.aux])

    def _adapt(self, u: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``u`` and ``tangent`` on the mesh equidistributing the orbit's estimated error (with
        ``mesh_tol``, on the NTST that meets it: :func:`~.collocation.mesh.intervals_for`), ``u``
        corrected there on the plane normal to the tangent and the tangent taken anew there (oriented
        along the interpolated one, which is no tangent of the new mesh: beside a cusp it was off by
        more than any turn the next step may make, and the curve ended on the corrector); the old mesh
        kept if that correction fails or moves the parameters or the period too far
        (:func:`~.collocation.mesh.shifted`)."""
        kept = (self.mesh, self.reference, self.aux_reference)
        old = self.mesh
        before = u[slice(self.layout.period, self.defining.aux.start)]  # T, q1, q2 on the old layout
        self._use(self._adapted_mesh(u))
        new, t = self._onto_mesh(u, old), self._onto_mesh(tangent, old)
        self._references(new)
        try:
            corrected = self._correct(new, self.weights() * t, f"{self.kind} on the adapted mesh")
            scalars = slice(self.layout.period, self.defining.aux.start)  # on the new mesh's layout
            if shifted(before, corrected[scalars]):
                raise ConvergenceError("the correction on the adapted mesh left the curve")
            return corrected, tangent_at(self, corrected, t)
        except ConvergenceError:
            self._use(kept[0])
            self.reference, self.aux_reference = kept[1:]
            return u, tangent

    def _errors(self, u: np.ndarray) -> np.ndarray:
        """The estimated error each interval adds to ``u``'s orbit (its defects')."""
        x, data = self._orbit(u)
        return defect_errors(self.system.defects(x, data), self.layout.profile_of(u))

    def _adapted_mesh(self, u: np.ndarray) -> Mesh:
        """The mesh equidistributing the estimated error of ``u``'s orbit: with ``mesh_tol``, its
        defects' (:func:`~.collocation.mesh.defect_errors`) on the NTST that meets the tolerance, else
        the interpolation error's on the current NTST."""
        profile = self.layout.profile_of(u)
        if self.mesh_tol is None:
            return adapt_mesh(self.mesh, profile)[0]
        errors = self._errors(u)
        ntst = intervals_for(self.mesh, errors, self.mesh_tol)
        return adapt_mesh(self.mesh, profile, ntst, errors, self.mesh_tol)[0]

    def _onto_mesh(self, u: np.ndarray, old: Mesh) -> np.ndarray:
        """``u`` (or a tangent) given on mesh ``old`` (of any NTST) on the current one: the orbit's
        profile interpolated, ``T`` and ``q`` kept, the eigenfunction moved as
        :meth:`~.defining_systems.CycleBifurcationSystem.aux_on_mesh` does (not periodic for PD, NS)."""
        n, u = self.layout.n_states, np.asarray(u, float)
        source = self._defining_for(old.ntst)
        size = old.n_nodes * n
        profile = old.evaluate(u[:size].reshape(-1, n), self.mesh.nodes).ravel()
        aux = source.aux_on_mesh(u[source.aux], old, self.mesh)
        return np.concatenate([profile, u[size : source.aux.start], aux])

    def on_current(self, point: Point) -> np.ndarray:
        if np.array_equal(point.info["mesh"], self.mesh.points):
            return point.u
        return self._onto_mesh(point.u, Mesh(point.info["mesh"], point.info["ncol"]))

    # --- output and resonances -------------------------------------------------------------------
    def angle(self, u: np.ndarray) -> float:
        """The NS angle ``theta`` in ``[0, pi]`` (the multipliers ``exp(+-i theta)``)."""
        return folded_angle(float(u[self.defining.aux][-1]))

    def critical_multiplier(self, u: np.ndarray) -> complex:
        """1 (LPC), -1 (PD) or ``exp(i theta)`` (NS)."""
        if self.kind == "NS":
            return complex(np.exp(1j * self.angle(u)))
        return 1.0 if self.kind == "LPC" else -1.0

    def point(self, u: np.ndarray) -> Point:
        lay, q = self.layout, self.natural(u)
        hi, lo = self.mesh.extrema(lay.profile_of(u))
        period = float(u[lay.parameter - 1])
        values = {self.parameters[0]: float(q[0]), self.parameters[1]: float(q[1]), "period": period}
        for name, a, b in zip(self.state_names, hi, lo, strict=True):
            values[f"max_{name}"], values[f"min_{name}"] = float(a), float(b)
        if self.kind == "NS":
            values["angle"] = self.angle(u)
        mu = self._multipliers(u)
        near = np.sort(np.abs(mu - self.critical_multiplier(u)))
        info = {
            # at a fold of cycles 1 is a double multiplier (the trivial one and the critical one)
            "critical_multiplier_error": float(near[1] if self.kind == "LPC" else near[0]),
            "mesh_error": mesh_error(self.mesh, lay.profile_of(u)),
            "mesh": self.mesh.points.copy(),
            "ncol": self.mesh.ncol,
        }
        return Point(u=np.array(u, float), values=values, spectrum=mu, info=info)

    def _multipliers(self, u: np.ndarray) -> np.ndarray:
        """The Floquet multipliers of the orbit at ``u``."""
        return floquet_multipliers(self.system.jacobian_blocks(*self._orbit(u)), self.layout.n_states)

    def _fold_torus(self, u: np.ndarray, multipliers: np.ndarray | None = None) -> float:
        """The LPNS test at ``u`` (:func:`~flutter_casadi.periodic.defining_systems.fold_torus_test`)."""
        mu = self._multipliers(u) if multipliers is None else multipliers
        return fold_torus_test(self.kind, mu, self._theta(u) if self.kind == "NS" else 0.0)

    def test_functions(self, point: Point, tangent: np.ndarray) -> dict[str, float]:
        """NS: the resonance angles; LPC: the tangent's ``q1`` component ``CP`` (it vanishes where the
        curve turns in ``q1``; at a cusp of cycles its ``q2`` component, ``CP_q2``, with it); both: the
        fold-torus test ``LPNS``."""
        if self.kind == "PD":
            return {}
        tests = {"LPNS": self._fold_torus(point.u, point.spectrum)}
        if self.kind == "LPC":
            i = self.parameter_index
            return {"CP": float(tangent[i]), "CP_q2": float(tangent[i + 1]), **tests}
        return {**resonance_angles(self._theta(point.u)), **tests}

    def _theta(self, u: np.ndarray) -> float:
        """``theta`` as continued (not folded: R1 and R2 are where it passes 0 and pi)."""
        return float(u[self.defining.aux][-1])

    def locate(self, name: str, before: Point, after: Point, tangent: np.ndarray, guess: np.ndarray):
        """A strong resonance between two points of an NS curve, by the engine's secant search on
        its test (a function of ``theta`` alone); on an LPC curve a cusp of cycles (:meth:`_cusp`)."""
        if name == "CP":
            return self._cusp(before, after, tangent, guess)
        if name == "LPNS":
            return self._fold_torus_point(before, after)
        ua, ub = self.on_current(before), self.on_current(after)
        found = locate_on_branch(self, lambda u: resonance_angles(self._theta(u))[name], ua, ub)
        if found is None:
            return None
        theta = self.angle(found[0])
        return Event(name, found[0], found[1], {"angle": theta, "k": float(np.cos(theta))})

    def _cusp(self, before: Point, after: Point, tangent: np.ndarray, guess: np.ndarray) -> Event | None:
        """A cusp of cycles: where the curve's tangent in the parameter plane reverses (both of its
        components change sign over the step; one alone is a turn of the curve, no special point).
        The engine's secant guess corrected onto the curve on the plane normal to the tangent; not
        located by a defining system of its own (``located`` False)."""
        a, b = (p.info.get("tests", {}).get("CP_q2", np.nan) for p in (before, after))
        if not a * b < 0:
            return None
        try:
            u = self._correct(guess, self.weights() * tangent, "LPC curve at a cusp of cycles")
        except ConvergenceError:
            u = guess
        return Event("CP", u, False, {"cusp": "of cycles: the fold curve turns back in both parameters"})

    def _fold_torus_point(self, before: Point, after: Point) -> Event | None:
        """A fold-torus point LPNS (multipliers 1, 1 and ``exp(+-i theta)``), where the LPC and NS
        curves touch: the zero of the LPNS test by the engine's secant search. On an LPC curve a zero
        without a complex pair on the unit circle is a neutral saddle (a real pair ``m, 1/m``), no
        bifurcation: None; on an NS curve one where no multiplier besides the trivial one is near 1
        (the test's choice of multipliers jumped), None too. Such a zero whose point was only
        interpolated (the corrector failed in the search) is said in the curve's notes."""
        found = locate_on_branch(self, self._fold_torus, self.on_current(before), self.on_current(after))
        if found is None:
            return None
        u, located = found
        mu = self._multipliers(u)
        if self.kind == "LPC":
            pair = torus_pair(mu)
            if pair is None:
                complex_pairs = np.abs(np.abs(mu[np.abs(mu.imag) > 1e-4]) - 1.0)
                if not located and complex_pairs.size:  # a torus pair the interpolation may have missed
                    self._drop(u, f"its nearest complex pair {complex_pairs.min():.1e} off the unit circle")
                return None
            data = {"angle": float(np.angle(pair)), "k": float(pair.real)}
        else:
            test = abs(self._fold_torus(u, mu))
            if test > 1e-4:
                if not located:
                    self._drop(u, f"its test {test:.1e} there")
                return None
            data = {}
        return Event("LPNS", u, located, {**data, "fold_torus": "a fold of cycles with a torus pair"})

    def _drop(self, u: np.ndarray, why: str) -> None:
        """Say in the curve's notes that an LPNS zero, only interpolated (the corrector failed in
        the search), was not taken."""
        where = ", ".join(f"{q} = {v:.8g}" for q, v in zip(self.parameters, self.natural(u), strict=True))
        self.dropped.append(f"LPNS zero at {where} not taken: interpolated (the corrector failed), {why}")

    def special_point(self, event: Event, index: int) -> SpecialPoint:
        point = self.point(event.u)
        params = {**self.params, **dict(zip(self.parameters, self.natural(event.u), strict=True))}
        v = point.values
        data = {
            "period": v["period"],
            "max": {s: v[f"max_{s}"] for s in self.state_names},
            "min": {s: v[f"min_{s}"] for s in self.state_names},
            "multipliers": point.spectrum,
            **({"angle": v["angle"], "k": float(np.cos(v["angle"]))} if self.kind == "NS" else {}),
            **event.data,
        }
        return SpecialPoint(
            event.type, index, params, self.layout.profile_of(event.u)[0].copy(), data, event.u
        )


def _generalised_hopf(problem: CycleBifurcationCurve, branch: Branch, at_start: bool) -> None:
    """Label the end where the cycles shrank with a GH point: ``q`` extrapolated to zero amplitude.

    Near a generalised-Hopf point both parameters are smooth in the squared amplitude ``a^2`` along
    the curve; the quadratic through the last three points is evaluated at ``a^2 = 0``.
    """
    points = branch.points[:3] if at_start else branch.points[-3:]
    a2 = np.array(
        [max(p.values[f"max_{s}"] - p.values[f"min_{s}"] for s in branch.state_names) for p in points]
    )
    a2 = a2**2
    q = [
        float(np.polyval(np.polyfit(a2, [p.values[name] for p in points], 2), 0.0))
        for name in problem.parameters
    ]
    end = points[0] if at_start else points[-1]
    branch.special.insert(
        0 if at_start else len(branch.special),
        SpecialPoint(
            "GH",
            0 if at_start else branch.n_points - 1,
            {**problem.params, **dict(zip(problem.parameters, q, strict=True))},
            problem.layout.profile_of(end.u)[0].copy(),
            {"located": False, "note": "extrapolated to zero amplitude from the last three points"},
            end.u.copy(),
        ),
    )


def _drop_zigzags(curve: Branch) -> None:
    """Drop the CP labels that come in runs, each within :data:`ZIGZAG_STEPS` points of the last:
    the fold curve reversed and resumed at once, a zigzag of the corrector (where the mesh only just
    resolves the orbit's corners), not as many cusps of cycles (after a cusp the curve runs back
    along itself). A run of an even number of labels reverses the curve not at all and is dropped
    whole; of an odd number, once, and its middle label is kept as the cusp. Each run is stated in
    ``curve.notes``."""
    runs: list[list[SpecialPoint]] = []
    for s in (s for s in curve.special if s.type == "CP"):
        if runs and s.index - runs[-1][-1].index <= ZIGZAG_STEPS:
            runs[-1].append(s)
        else:
            runs.append([s])
    dropped = set()
    for run in (r for r in runs if len(r) > 1):
        kept = run[len(run) // 2] if len(run) % 2 else None
        dropped |= {id(s) for s in run if s is not kept}
        where = "; ".join(", ".join(f"{q} = {s.params[q]:.8g}" for q in curve.parameters) for s in run)
        fate = "dropped" if kept is None else f"one kept, at point {kept.index}, the others dropped"
        curve.notes.append(
            f"{len(run)} CP labels within {run[-1].index - run[0].index} steps ({where}): {fate}, "
            "the fold curve reversing and resuming (a corrector zigzag, not cusps of cycles)"
        )
    curve.special = [s for s in curve.special if id(s) not in dropped]


def _resonance_note(curve: Branch) -> str:
    """What the NS curve says about strong resonances: those found, or their absence over its ``k``."""
    k = np.cos(curve.column("angle"))
    found = [
        f"{s.type} ({RESONANCES[s.type]}) at "
        + ", ".join(f"{p} = {s.params[p]:.8g}" for p in curve.parameters)
        for s in curve.special
        if s.type in RESONANCES
    ]
    if found:
        return "strong resonances on the torus curve: " + "; ".join(found)
    span = f"k = cos(theta) from {k.min():.6g} to {k.max():.6g}"
    return f"no strong resonance (1:1 to 1:4) on the torus curve: {span}"


def cycle_bifurcation_curve(
    model: Model,
    branch: Branch,
    special_point: SpecialPoint,
    plane: CurvePlane,
    settings: Settings | None = None,
    progress: bool = False,
    adapt_every: int | None = None,
    mesh_tol: float | None = MESH_TOL,
) -> Branch:
    """Continue the located LPC, PD, NS or HOM ``special_point`` of the periodic ``branch`` in ``plane``.

    ``q1``, the plane's first parameter, must be the branch's own. The curve is traced both ways from
    the point until it leaves one of the plane's ranges, closes, the corrector fails, or its cycles
    shrink onto the equilibrium (on an LPC curve a GH special point, extrapolated, ends it there).
    Points carry ``q1``, ``q2``, ``period``, ``max_NAME``/``min_NAME`` per state (and ``angle``,
    ``theta``, on NS curves), the Floquet multipliers as their spectrum and
    ``info["critical_multiplier_error"]``. A HOM point's curve is its long-period orbit followed at
    a period doubled where the curve's error would exceed the families' HOM tolerance
    (:func:`~flutter_casadi.periodic.homoclinic.homoclinic_curve`). The curve starts on
    the mesh of the point's refined location (``data["orbit"]``) where it has one, else on the
    branch point's. ``adapt_every``: steps between mesh adaptations, each choosing the NTST for the
    estimated error ``mesh_tol`` (None: the NTST kept) and equidistributing
    (0: the start's mesh throughout; by default 0, and 3 for HOM);
    the plane's marks are labelled UZ (each a point of the curve, corrected onto it).
    """
    free, scales = plane.free, plane.scales
    if special_point.type not in (*CURVE_KINDS, "HOM") or special_point.u is None:
        raise InputError(
            f"a curve of cycles starts from an LPC, PD, NS or HOM point of a periodic branch, "
            f"got {special_point.type}"
        )
    if branch.parameters[0] != free[0]:
        raise InputError(f"the first free parameter must be the branch's own, {branch.parameters[0]}")
    start = branch.points[special_point.index]
    mesh, orbit = Mesh(start.info["mesh"], start.info["ncol"]), special_point.u
    if "orbit" in special_point.data:  # located again on a mesh adapted to it: the better start
        mesh, orbit = special_point.data["orbit"]
    if special_point.type == "HOM":
        every = HOM_ADAPT_EVERY if adapt_every is None else adapt_every
        fixed = FixedPeriodProblem(model, free, special_point.params, mesh, orbit, every, mesh_tol=mesh_tol)
        return homoclinic_curve(fixed, plane, settings, progress)
    kind, params, every = special_point.type, special_point.params, adapt_every or 0
    problem = CycleBifurcationCurve(model, kind, free, params, scales, mesh, orbit, every, mesh_tol=mesh_tol)
    indices = (problem.parameter_index, problem.parameter_index + 1)
    label = f"{special_point.type} curve" if progress else None
    curve = continue_curve(problem, problem.u0, indices, plane, settings, corrector="newton", progress=label)
    if problem.kind == "LPC":
        _drop_zigzags(curve)
        for at_start, stop in zip((True, False), curve.stops, strict=True):
            if stop.reason is StopReason.SPECIAL_POINT and curve.n_points >= 3:
                _generalised_hopf(problem, curve, at_start)
    if problem.kind == "NS":
        curve.notes.append(_resonance_note(curve))
    curve.notes.extend(problem.dropped)
    return curve
