"""Families of periodic orbits: from every Hopf point or a simulated orbit, with their ends.

:func:`continue_orbits` wraps the engine for orbit families: a family whose period has grown past
``hom_ratio`` (10) times its first orbit's while its parameter stopped moving (to ``HOM_TOL`` over a
doubling of the period), or whose corrector fails past half of that, ends at a special point HOM,
the long-period approximation of a homoclinic orbit (AUTO's practice); the problem ends the branch
through the engine's stop hook (:meth:`PeriodicProblem.end_of_branch`).
:func:`periodic_branches` follows the family of every located Hopf point of an equilibrium diagram
(ended where it shrinks back onto an equilibrium), :func:`simulated_family` the family through the
orbit a time simulation settles on, both ways. Detections dropped on location (their defining
system did not converge) are listed in ``branch.notes``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from contextlib import suppress

import numpy as np

from ..core import interrupt
from ..core.branch import Branch, SpecialPoint, Stop, StopReason, join_opposite
from ..core.continuation import Settings, continue_branch, trace_both_ways
from ..core.problem import Event
from ..core.scales import to_internal
from ..errors import ConvergenceError
from ..model.ode import Model
from .collocation.mesh import MESH_TOL, Mesh, shifted
from .problem import TAIL_TOL, PeriodicProblem
from .switching import crossing_family, period_doubled, settled_orbit
from .symmetry import MirrorError, breaks_symmetry, mirror_family

HOM_RATIO = 10.0  # past this many times its first orbit's period, a family whose parameter converged ends
HOM_LIMIT = 1000.0  # a family whose period exceeds this many times its first orbit's ends at HOM


def periodic_branches(
    model: Model,
    branches: Sequence[Branch],
    param: str,
    lo: float,
    hi: float,
    params: Mapping[str, float] | None = None,
    marks: Sequence[float] = (),
    settings: Settings | None = None,
    progress: bool = False,
    ntst: int = 40,
    ncol: int = 4,
    amplitude: float = 1e-3,
    hom_ratio: float | None = HOM_RATIO,
    orbit_starts: Sequence[Mapping] = (),
    scale: str = "linear",
    state_bounds: Mapping[str, float] | None = None,
    switch_cycles: bool = True,
    max_families: int = 12,
    mesh_tol: float | None = MESH_TOL,
    period_doubling: bool = False,
    period_marks: Sequence[float] = (),
) -> list[Branch]:
    """The periodic orbit families born at every located Hopf point of the equilibrium ``branches``.

    Each family starts from :meth:`PeriodicProblem.from_hopf` (amplitude ``amplitude`` times
    ``1 + |x0|``) and is continued in ``param`` within ``[lo, hi]``, with UZ points at ``marks``. A
    Hopf point where a family already computed from the same equilibrium branch ended is skipped
    (the family from HB2 that returns to HB1 is not traced twice); a family that shrinks back onto
    an equilibrium ends there (:meth:`PeriodicProblem.has_collapsed`). ``branch.parent`` is the
    equilibrium branch and the index of its HB special point. A family whose period passes
    ``hom_ratio`` times its first orbit's ends at HOM (:func:`continue_orbits`). Each of
    ``orbit_starts`` (``{"state": [...], "t_end": T}``) adds the family through the orbit a time
    simulation from ``state`` settles on by ``t_end`` (:func:`simulated_family`). ``scale`` is the
    scale ``param`` is continued on; a family ends where an orbit's ``max |NAME|`` passes
    ``state_bounds[NAME]``. The collocation meshes start with ``ntst`` intervals of ``ncol`` points
    and are adapted along each family to the estimated error ``mesh_tol`` (intervals added or removed,
    :meth:`PeriodicProblem.intervals_needed`); ``mesh_tol=None`` keeps ``ntst`` fixed. With
    ``switch_cycles`` the families crossing them at their BPC points follow, with ``period_doubling``
    those born at their PD points too (:func:`switched_families`), up to ``max_families`` in all.
    ``period_marks`` are periods labelled UZ on every family (with ``marks``, the parameter's).
    """
    found: list[Branch] = []
    problems: list[PeriodicProblem | None] = []  # None: a mirror image, switched as its original is
    hopf = [(eq, k, hb) for eq in branches if eq.kind == "equilibrium" for k, hb in enumerate(eq.special)]
    origins: list[tuple[SpecialPoint, int]] = []  # the Hopf point of each family from one, its index
    twins: dict[int, int] = {}  # index of a mirrored family -> index of its original
    with interrupt.partial():  # a signal between families keeps those traced
        for eq, k, hb in hopf:
            if interrupt.stopping(found):
                return found
            if hb.type != "HB" or not hb.data.get("located") or "eigenvector" not in hb.data:
                continue
            if any(_ends_at(b, hb, param, lo, hi, scale) for b in found if b.parent and b.parent[0] == eq.id):
                continue
            twin = next((j for h, j in origins if _mirror_points(h, hb) and model.is_odd(hb.params)), None)
            if twin is not None and problems[twin] is not None:
                with suppress(MirrorError):  # else computed as any other
                    branch = mirror_family(found[twin], problems[twin])
                    branch.parent = (eq.id, k)
                    twins[len(found)] = twin
                    found.append(branch)
                    problems.append(None)
                    continue
            problem = _first_orbit(
                model, {**(params or {}), **hb.params}, param, hb, amplitude, ntst, ncol, scale
            )
            problem.state_bounds = dict(state_bounds or {})
            problem.end_on_collapse = True
            problem.mesh_tol, problem.period_marks = mesh_tol, tuple(period_marks)
            branch = continue_orbits(
                problem,
                lo,
                hi,
                marks,
                settings,
                hom_ratio,
                progress=f"cycles from HB {k}" if progress else None,
            )
            branch.parent = (eq.id, k)
            origins.append((hb, len(found)))
            found.append(branch)
            problems.append(problem)
        for n, start in enumerate(orbit_starts):
            if interrupt.stopping(found):
                break
            branch, problem = simulated_family(
                model, param, lo, hi, params, start, marks, settings, ntst, ncol, hom_ratio, scale, mesh_tol,
                progress=f"cycles from simulation {n}" if progress else None, period_marks=period_marks,
            )  # fmt: skip
            found.append(branch)
            problems.append(problem)
        if switch_cycles and not interrupt.stopping(found):
            first = max((b.id for b in branches), default=-1) + 1
            types = ("PD", "BPC") if period_doubling else ("BPC",)
            children = switched_families(
                problems, found, lo, hi, marks, settings, first, max_families - len(found), types, progress
            )
            found += _with_mirrored_children(found, problems, children, twins, first, max_families)
    return found


def _mirror_points(a: SpecialPoint, b: SpecialPoint) -> bool:
    """Whether Hopf points ``a`` and ``b`` are mirror images: equal parameters, opposite states off 0."""
    x, y = np.ravel(a.state), np.ravel(b.state)
    same = all(np.isclose(a.params[n], b.params.get(n, np.nan), rtol=1e-12, atol=1e-14) for n in a.params)
    return same and np.max(np.abs(x)) > 1e-12 and bool(np.allclose(x, -y, rtol=1e-9, atol=1e-14))


def _with_mirrored_children(
    families: Sequence[Branch],
    problems: Sequence[PeriodicProblem | None],
    children: list[Branch],
    twins: Mapping[int, int],
    first: int,
    limit: int,
) -> list[Branch]:
    """``children`` (ids from ``first + len(families)``) and the mirror image of each descending from
    an original of ``twins`` (mirrored family index -> original index), taken by symmetry as the
    twin's own switches, up to ``limit`` families in all. Each image is checked with the original's
    problem (one model and parameter set); a child whose image is no orbit is left without one."""
    images = {first + j: (first + i, problems[j]) for i, j in twins.items()}  # original id -> image id
    out = list(children)
    for n, child in enumerate(children):
        if len(families) + len(out) >= limit:
            break
        if child.parent is None or child.parent[0] not in images:
            continue
        parent, problem = images[child.parent[0]]
        try:
            image = mirror_family(child, problem)
        except MirrorError as exc:
            child.notes.append(f"its mirror image not taken: {exc}")
            continue
        image.parent = (parent, child.parent[1])
        images[first + len(families) + n] = (first + len(families) + len(out), problem)
        out.append(image)
    return out


def switched_families(
    problems: Sequence[PeriodicProblem | None],
    families: Sequence[Branch],
    lo: float,
    hi: float,
    marks: Sequence[float] = (),
    settings: Settings | None = None,
    first_id: int = 0,
    limit: int = 12,
    types: Sequence[str] = ("PD", "BPC"),
    progress: bool = False,
) -> list[Branch]:
    """The families born at the located special points of ``types`` (PD, BPC) of ``families`` (each
    computed with the matching one of ``problems``; None: not switched), and at theirs in turn, up to
    ``limit`` families.
    A switch that fails gives a branch of its start alone, ended ``not_started`` with the reason
    (``progress``: a bar per family on a terminal).

    At a PD the period-doubled family (:func:`~flutter_casadi.periodic.switching.period_doubled`; its
    two directions are the same family half a period apart); at a BPC the crossing family, both
    halves joined into one branch (:func:`~flutter_casadi.periodic.switching.crossing_family`).
    ``branch.parent`` is ``(id, index of the special point)``, the ids of ``families`` being
    ``first_id``, ``first_id + 1``, ... in order (the new ones follow them).
    """
    ids = {id(b): first_id + k for k, b in enumerate(families)}
    pairs = [(b, p) for b, p in zip(families, problems, strict=True) if p is not None]
    queue = [(b, p, s) for b, p in pairs for s in b.special_of(*types)]
    found: list[Branch] = []
    with interrupt.partial():  # a signal between families keeps those traced
        while queue and len(found) < limit and not interrupt.stopping(found):
            parent, problem, sp = queue.pop(0)
            if not sp.data.get("located"):
                continue
            if _on_homoclinic_approach(parent, sp):
                name = parent.parameters[0]
                parent.notes.append(
                    f"{sp.type} at {name} = {sp.params[name]:.10g} not followed: on the family's approach "
                    "to its homoclinic orbit (past its second fold, where folds and branch points accumulate)"
                )
                continue
            label = f"cycles from {sp.type} of family {ids[id(parent)]}" if progress else None
            try:
                child, new = _switched(problem, parent, sp, lo, hi, marks, settings, label)
            except ConvergenceError as exc:
                child, new = _unstarted(parent, sp, exc), None
            child.parent = (ids[id(parent)], parent.special.index(sp))
            ids[id(child)] = first_id + len(families) + len(found)
            found.append(child)
            if new is not None:
                queue += [(child, new, s) for s in child.special_of(*types)]
    return found


def _on_homoclinic_approach(branch: Branch, sp: SpecialPoint) -> bool:
    """Whether ``sp`` lies past the second fold (LPC) from the family's start (the point of arclength 0)
    on a family that ends at a homoclinic orbit: there its parameter spirals into the homoclinic value,
    with folds and branch points of cycles accumulating (Shil'nikov's wiggles), each the birth of
    another family that spirals into the same orbit."""
    if not any(stop.reason is StopReason.HOMOCLINIC for stop in branch.stops):
        return False
    origin = int(np.argmin([abs(p.arclength) for p in branch.points]))
    low, high = sorted((origin, sp.index))
    return sum(low < s.index < high for s in branch.special_of("LPC")) >= 2


def _unstarted(parent: Branch, sp: SpecialPoint, exc: Exception) -> Branch:
    """The family that could not start at ``sp`` of ``parent``: that orbit alone, ended ``not_started``."""
    name = parent.parameters[0]
    why = f"no family from the {sp.type} at {name} = {sp.params[name]:.10g}: {exc}"
    point = parent.points[sp.index]
    start = SpecialPoint("EP", 0, sp.params, sp.state, dict(sp.data), sp.u)
    branch = Branch(parent.kind, parent.parameters, parent.params, parent.state_names, [point], [start])
    branch.stops, branch.notes = [Stop(StopReason.NOT_STARTED, why)], [why]
    return branch


def _switched(problem, parent, sp, lo, hi, marks, settings, progress=None) -> tuple[Branch, PeriodicProblem]:
    """The family from one PD or BPC point ``sp`` of ``parent`` (computed with ``problem``)."""
    if sp.type == "PD":
        doubled = period_doubled(problem, problem.on_current(parent.points[sp.index]))
        return continue_orbits(doubled, lo, hi, marks, settings, progress=progress), doubled
    new = crossing_family(problem, parent, sp)

    def half(sign: float) -> Branch:
        return continue_orbits(
            new, lo, hi, marks, settings, HOM_RATIO, sign * new.start_direction, progress, exact_tangent=True
        )

    if new.model.is_odd(new.params) and breaks_symmetry(
        new.mesh, sp.u, new.start_direction, len(new.state_names)
    ):
        forward = half(1.0)
        with suppress(MirrorError):  # the half along -d is the image of the half along d
            return join_opposite(mirror_family(forward, new), forward), new
        return join_opposite(half(-1.0), forward), new
    return trace_both_ways(half), new


def _first_orbit(
    model: Model,
    params: Mapping[str, float],
    param: str,
    hb: SpecialPoint,
    amplitude: float,
    ntst: int,
    ncol: int,
    scale: str,
    tries: int = 3,
) -> PeriodicProblem:
    """:meth:`PeriodicProblem.from_hopf` at ``hb`` with ``amplitude (1 + |x0|)``, retried at a tenth of
    the amplitude (up to ``tries`` in all) where the first orbit does not converge: near a freeplay
    edge the Hopf orbit of the default size may already reach far into the nonlinearity."""
    size = amplitude * (1 + np.linalg.norm(hb.state))
    start = (model, params, param, hb.state, hb.data["eigenvector"], hb.data["omega"])
    for _ in range(tries - 1):
        try:
            return PeriodicProblem.from_hopf(*start, size, ntst, ncol, scale=scale)
        except ConvergenceError:
            size /= 10
    return PeriodicProblem.from_hopf(*start, size, ntst, ncol, scale=scale)


def continue_orbits(
    problem: PeriodicProblem,
    lo: float,
    hi: float,
    marks: Sequence[float] = (),
    settings: Settings | None = None,
    hom_ratio: float | None = HOM_RATIO,
    direction: np.ndarray | None = None,
    progress: str | None = None,
    exact_tangent: bool = False,
) -> Branch:
    """Follow the family of ``problem.start`` in its parameter within ``[lo, hi]``; HOM at period blow-up.

    With ``hom_ratio``, an orbit whose period exceeds ``hom_ratio`` times the first orbit's, and whose
    parameter moved less than ``HOM_TOL`` (relative) since the period was half as long, ends the
    branch at a special point HOM: the family approaches a homoclinic orbit (the period grows
    without bound while the parameter converges to the homoclinic value), as in AUTO, where a
    long-period orbit stands for the homoclinic one; a period of ``HOM_LIMIT`` times the first ends
    it whatever the parameter does. The HOM point carries period, params, max/min and stability
    like every periodic special point, and ``error``: the parameter's drift over that doubling.
    ``direction`` orients the first tangent (default ``problem.start_direction``, else increasing
    parameter); with ``exact_tangent`` it is the first tangent (a start at a branch point of cycles,
    :func:`~flutter_casadi.periodic.switching.crossing_family`).
    """
    problem.restart()  # on the start's mesh: the layout of start, start_direction and the bounds
    index = problem.parameter_index
    T0 = float(problem.start[problem.layout.period])
    problem.homoclinic_after = None if hom_ratio is None else hom_ratio * T0
    problem.max_period = None if hom_ratio is None else HOM_LIMIT * T0
    direction = problem.start_direction if direction is None else direction
    bounds = {index: (to_internal(lo, problem.scale), to_internal(hi, problem.scale))}
    branch = continue_branch(
        problem, problem.start, direction, settings, bounds=bounds,
        exact_tangent=exact_tangent, progress=progress,
    )  # fmt: skip
    if (
        problem.blown_up is None
        and hom_ratio is not None
        and branch.stops[-1].reason in (StopReason.CORRECTOR_FAILED, StopReason.POINT_FAILED)
    ):
        # the corrector (or the multipliers, overflowing) gave up on an orbit already of long period
        # (above half the HOM threshold): the same approach to a homoclinic orbit, with the last orbit
        # computed as its approximation
        last = branch.points[-1]
        if last.values["period"] > 0.5 * hom_ratio * branch.points[0].values["period"]:
            problem.blown_up = problem.on_current(branch.points.pop())
            problem.homoclinic_error = problem.parameter_drift(problem.blown_up)
            branch.special = [sp for sp in branch.special if sp.index < branch.n_points]
    if problem.blown_up is not None:
        _end_at_homoclinic(problem, branch, hom_ratio)
    if problem.collapsed is not None:
        _end_on_equilibrium(problem, branch)
    _add_marks(problem, branch, marks, problem.period_marks)  # (it moves the mesh: the ends come first)
    branch.notes += problem.dropped
    problem.dropped = []
    return branch


def _add_marks(
    problem: PeriodicProblem, branch: Branch, marks: Sequence[float], period_marks: Sequence[float] = ()
) -> None:
    """UZ points where the parameter crosses each of ``marks`` (and the period each of
    ``period_marks``, as AUTO's user points on the period), located after the branch is traced: the
    orbit with that parameter (period) corrected and its mesh graded to it.

    (Not the engine's marks: near a homoclinic orbit the family is nearly vertical in the parameter
    and the orbit at a fixed parameter value may not converge, or collapse onto the saddle; such a
    crossing is skipped, rather than ending the branch.)
    """
    name = problem.parameters[0]
    for key, value in [(name, v) for v in marks] + [("period", v) for v in period_marks]:
        if abs(branch.points[0].values[key] - value) <= 1e-12 * (1 + abs(value)):  # at the start
            sp = problem.special_point(Event("UZ", problem.on_current(branch.points[0]), True), 0)
            sp.data["located"] = True
            branch.special.insert(1 if branch.special and branch.special[0].index == 0 else 0, sp)
        k = 0
        while k < branch.n_points - 1:
            a = branch.points[k].values[key] - value
            b = branch.points[k + 1].values[key] - value
            if not (a * b < 0 or (b == 0 and a != 0)):
                k += 1
                continue
            near = branch.points[k]  # its mesh was adapted to an orbit near the mark (not the last one)
            problem.mesh = Mesh(near.info["mesh"], near.info["ncol"])
            problem.reference = problem.layout.profile_of(near.u).copy()
            ua, ub = near.u, problem.on_current(branch.points[k + 1])
            size = min(problem.ranges(x).max() for x in (ua, ub))
            u = problem.orbit_at(ua + a / (a - b) * (ub - ua), key, value)
            if u is None or problem.ranges(u).max() < 0.5 * size:  # it collapsed onto the saddle
                k += 1  # no orbit at the mark here (none is invented)
                continue
            point = problem.point(u)
            point.arclength = 0.5 * (branch.points[k].arclength + branch.points[k + 1].arclength)
            branch.points.insert(k + 1, point)
            for sp in branch.special:
                if sp.index > k:
                    sp.index += 1
            at = next((i for i, sp in enumerate(branch.special) if sp.index > k + 1), len(branch.special))
            sp = problem.special_point(Event("UZ", u, True), k + 1)
            sp.data["located"] = True
            branch.special.insert(at, sp)
            k += 2


def _end_at_homoclinic(problem: PeriodicProblem, branch: Branch, hom_ratio: float) -> None:
    """Append the blown-up orbit as the branch's last point, labelled HOM (and EP, the end): on a mesh
    graded to it at its period (the branch's meshes lag its orbits, and near a homoclinic orbit the
    parameter is most sensitive to the discretisation), unless that correction fails or leaves it."""
    u, mesh, reference = problem.blown_up, problem.mesh, problem.reference
    before = u[[problem.layout.period, problem.parameter_index]]
    graded = problem.orbit_at(u, "period", float(before[0]))
    if graded is not None and not shifted(before, graded[[problem.layout.period, problem.parameter_index]]):
        u = problem.blown_up = graded
    else:
        problem.mesh, problem.reference = mesh, reference
    _append_orbit(problem, branch, u)
    sp = problem.special_point(Event("HOM", u, False), branch.n_points - 1)
    sp.data["period_ratio"] = hom_ratio
    sp.data["located"] = False  # the homoclinic orbit itself is approximated, not located
    if problem.homoclinic_error is not None:
        sp.data["error"] = problem.homoclinic_error
    # on the homoclinic tail the family is vertical in the parameter: LPC/PD/NS/BPC detected there at
    # the converged parameter are its rounding, not bifurcations (dropped, with a note)
    p_hom, name = problem.natural(u), problem.parameters[0]
    near = TAIL_TOL * (1 + abs(p_hom))
    tail = [
        s for s in branch.special
        if s.type in ("LPC", "PD", "NS", "BPC") and abs(s.params[name] - p_hom) < near
    ]  # fmt: skip
    branch.special = [s for s in branch.special if s not in tail]
    branch.notes += [
        f"{s.type} at {name} = {s.params[name]:.10g} on the homoclinic tail dropped" for s in tail
    ]
    branch.special.append(sp)
    end = problem.special_point(Event("EP", u, True), branch.n_points - 1)
    end.data["located"] = True
    branch.special.append(end)
    why = (
        ""
        if branch.stops[-1].reason is StopReason.HOMOCLINIC
        else f" (the corrector failed: {branch.stop_reason})"
    )
    branch.end(
        StopReason.HOMOCLINIC,
        f"period blow-up (homoclinic, HOM) at {name} = {p_hom:.10g}: "
        f"period {u[problem.layout.period]:.6g}{why}",
    )


def _append_orbit(problem: PeriodicProblem, branch: Branch, u: np.ndarray):
    """Append orbit ``u`` (one the stop hook kept) as the branch's last point, in place of its EP."""
    if branch.special and branch.special[-1].type == "EP" and branch.special[-1].index == branch.n_points - 1:
        branch.special.pop()
    point = problem.point(u)
    last = branch.points[-1]
    point.arclength = last.arclength + float(
        np.sqrt(np.sum(problem.weights() * (u - problem.on_current(last)) ** 2))
    )
    branch.points.append(point)
    return point


def _end_on_equilibrium(problem: PeriodicProblem, branch: Branch) -> None:
    """End the family at the orbit that shrank back onto the equilibrium (at another Hopf point),
    an EP: appended as the last point unless it is the last one already
    (:meth:`PeriodicProblem.has_collapsed` ended the branch there)."""
    u = problem.collapsed
    if u is None:
        return
    if np.array_equal(u, branch.points[-1].u):
        point = branch.points[-1]
    else:
        point = _append_orbit(problem, branch, u)
        end = problem.special_point(Event("EP", u, True), branch.n_points - 1)
        end.data["located"] = True
        branch.special.append(end)
    value = point.values[problem.parameters[0]]
    branch.end(
        StopReason.COLLAPSED,
        f"the orbits shrank onto the equilibrium at {problem.parameters[0]} = {value:.10g} (HB)",
    )


def _ends_at(branch: Branch, hb: SpecialPoint, param: str, lo: float, hi: float, scale: str) -> bool:
    """Whether ``branch`` ended (shrinking to an equilibrium) at the Hopf point ``hb``: its last
    orbit's parameter within 1e-3 of the range (on ``scale``) and its box of extrema around ``hb``'s
    equilibrium (not around a mirror image at the same parameter)."""
    last = branch.points[-1]
    span = to_internal(hi, scale) - to_internal(lo, scale)
    here, there = (to_internal(v, scale) for v in (last.values[param], hb.params[param]))
    x = np.ravel(hb.state)
    tol = 1e-9 * (1 + np.abs(x))
    hi_, lo_ = (np.array([last.values[f"{m}_{s}"] for s in branch.state_names]) for m in ("max", "min"))
    around = bool(np.all((lo_ - tol <= x) & (x <= hi_ + tol)))
    return abs(here - there) < 1e-3 * span and around and branch.stops[-1].reason is not StopReason.RANGE_END


def simulated_family(
    model: Model,
    param: str,
    lo: float,
    hi: float,
    params: Mapping[str, float] | None,
    start: Mapping,
    marks: Sequence[float] = (),
    settings: Settings | None = None,
    ntst: int = 40,
    ncol: int = 4,
    hom_ratio: float | None = HOM_RATIO,
    scale: str = "linear",
    mesh_tol: float | None = MESH_TOL,
    progress: str | None = None,
    period_marks: Sequence[float] = (),
) -> tuple[Branch, PeriodicProblem]:
    """The orbit family through the orbit a simulation settles on, followed both ways in ``param``
    (``progress``: the label of its bar on a terminal; ``period_marks``: periods labelled UZ).

    ``start = {"state": [...], "t_end": T, "bounds": {NAME: B} (optional: the branch ends where an
    orbit leaves |NAME| <= B)}`` (``params`` give the start value of ``param``); the settled orbit
    (:func:`settled_orbit`) starts :meth:`PeriodicProblem.from_orbit`, and the two halves are joined
    into one branch (``branch.parent`` is None). Returns the branch and its problem (for switching at
    its PD and BPC points).
    """
    t, y = settled_orbit(model, params, start["state"], float(start["t_end"]))
    problem = PeriodicProblem.from_orbit(
        model, params, param, t, y, ntst, ncol, scale=scale, mesh_tol=mesh_tol
    )
    problem.state_bounds = dict(start.get("bounds") or {})
    problem.period_marks = tuple(period_marks)

    def half(sign: float) -> Branch:
        problem.restart()  # on the start's mesh, for the direction's layout
        direction = np.zeros(problem.layout.size)
        direction[problem.parameter_index] = sign
        return continue_orbits(problem, lo, hi, marks, settings, hom_ratio, direction, progress)

    return trace_both_ways(half), problem
