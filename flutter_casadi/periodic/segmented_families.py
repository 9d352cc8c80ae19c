"""Families of segmented (hybrid) periodic orbits: started from a simulated orbit, continued by the
engine both ways, each end cut at its grazing, and continued past a grazing with the new signature.

A family of :class:`~.segmented.SegmentedOrbitProblem` orbits keeps its signature; where a segment's
duration (or an interior distance to a surface) passes zero, the orbit grazes a surface and the
continuation beyond is unphysical. Each half is traced until the first inadmissible point, the
grazing (``GR``) located before it, and cut there: the ``GR`` point is the half's end. At a grazing
where a segment vanished, :func:`signature_after_grazing` drops it and joins its neighbours (the two
crossings merged at the tangency), and :func:`switch_at_grazing` starts the family of the new
signature from the grazing orbit. :func:`segmented_branches` does it all from simulations: each start's
orbit, its family, and the families past its grazings.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from ..core import interrupt
from ..core.branch import Branch, SpecialPoint, Stop, StopReason
from ..core.continuation import Settings, arclength_system, continue_branch, trace_both_ways
from ..core.newton import newton
from ..core.problem import Event
from ..errors import ConvergenceError
from ..model.piecewise import PiecewiseModel
from ..simulation.piecewise import EventDrivenSimulator, PiecewiseOrbit, periodic_orbit
from .segmented import SegmentedOrbitProblem, Signature

GRAZING_OFFSET = 1e-3  # a family past a grazing starts this fraction of its amplitude inside it


def sampled_profiles(
    sim: EventDrivenSimulator, starts: np.ndarray, signature: Signature, durations, intervals: int, ncol: int
) -> list[np.ndarray]:
    """Node states ``(N m + 1, n)`` of each segment, integrated in its region from its start state."""
    profiles = []
    for region, y0, tau in zip(signature.regions, starts, durations, strict=True):
        times = np.linspace(0.0, float(tau), intervals * ncol + 1)
        sol = solve_ivp(
            sim.fields[region][0], (0.0, float(tau)), y0, method=sim.method, t_eval=times,
            rtol=sim.rtol, atol=sim.atol,
        )  # fmt: skip
        if sol.status < 0:
            raise ConvergenceError(f"sampling segment in {region!r}: {sol.message}")
        profiles.append(sol.y.T)
    return profiles


def problem_from_orbit(
    sim: EventDrivenSimulator, orbit: PiecewiseOrbit, param: str, intervals: int = 20, ncol: int = 4
) -> SegmentedOrbitProblem:
    """The segmented-orbit problem of a simulated orbit, its signature the orbit's, each segment on
    ``intervals`` uniform intervals."""
    signature = Signature(orbit.regions, orbit.surfaces)
    starts = np.vstack([orbit.state, orbit.crossing_states[:-1]])
    profiles = sampled_profiles(sim, starts, signature, orbit.durations, intervals, ncol)
    problem = SegmentedOrbitProblem(
        sim.model, signature, param, orbit.params, profiles, orbit.durations, ncol
    )
    row = np.zeros(problem.n_unknowns)
    row[problem.parameter_index] = 1.0
    return corrected_start(problem, row)


def corrected_start(
    problem: SegmentedOrbitProblem, row: np.ndarray, target: np.ndarray | None = None
) -> SegmentedOrbitProblem:
    """``problem`` with its start (node states sampled from a simulation, not yet a collocation
    solution) corrected by Newton with ``row . (u - target) = 0`` added (``target``: the start): the
    family then starts on itself, its first tangent that of the discretised family."""
    target = problem.u0 if target is None else target
    system = arclength_system(problem, row, target)
    problem.u0 = newton(system, problem.u0, 1e-12, 1e-12, 12, "segmented orbit start").x
    problem.restart()
    return problem


def cut_at_grazing(problem: SegmentedOrbitProblem, branch: Branch) -> Branch:
    """``branch`` (one half, from its start) up to its last admissible point: a located ``GR`` point
    before the first inadmissible one becomes the end (``EP`` beside it)."""
    bad = next((i for i, p in enumerate(branch.points) if i and not problem.admissible(p.u)), None)
    if bad is None:
        return branch
    branch.points = branch.points[:bad]
    branch.special = [s for s in branch.special if s.index < bad and s.type != "EP" or s.index == 0]
    last = branch.points[-1]
    grazing = [s for s in branch.special if s.type == "GR" and s.index == bad - 1]
    source = grazing[0] if grazing else problem.special_point(Event("EP", last.u, True), bad - 1)
    branch.special.append(
        SpecialPoint("EP", bad - 1, source.params, source.state, dict(source.data), source.u)
    )
    reason = "grazing" if grazing else "an inadmissible orbit (grazing not located)"
    branch.stops = [Stop(StopReason.SPECIAL_POINT, f"ended at {reason}: the signature changes here")]
    return branch


def continue_segmented(
    problem: SegmentedOrbitProblem,
    u0: np.ndarray | None = None,
    settings: Settings | None = None,
    bounds: Mapping[int, tuple[float, float]] | None = None,
    direction: np.ndarray | None = None,
) -> Branch:
    """The family through ``u0`` (default: the problem's start) traced both ways, each half cut at
    its grazing (:func:`cut_at_grazing`), the halves joined."""
    u0 = problem.u0 if u0 is None else u0
    if direction is None:
        direction = np.zeros(problem.n_unknowns)
        direction[problem.parameter_index] = 1.0

    def half(sign: float) -> Branch:
        problem.restart()
        branch = continue_branch(problem, u0, sign * direction, settings, dict(bounds or {}))
        return cut_at_grazing(problem, branch)

    return trace_both_ways(half)


def signature_after_grazing(signature: Signature, segment: int) -> Signature:
    """The signature without the vanished ``segment``: its neighbours (in the same region, on either
    side of the tangency) join into one segment; two segments leave one without crossings."""
    K = len(signature.regions)
    if K <= 2:
        keep = (segment + 1) % K
        return Signature((signature.regions[keep],), (None,))
    before, after = (segment - 1) % K, (segment + 1) % K
    regions, surfaces = list(signature.regions), list(signature.surfaces)
    surfaces[before] = surfaces[after]
    for index in sorted({segment, after}, reverse=True):
        del regions[index], surfaces[index]
    return Signature(tuple(regions), tuple(surfaces))


def switch_at_grazing(
    problem: SegmentedOrbitProblem, grazing: SpecialPoint, sim: EventDrivenSimulator, intervals: int = 20
) -> SegmentedOrbitProblem:
    """The problem of the signature past a vanishing-segment grazing, started from the grazing orbit
    (re-sampled by integration in the new segments' regions)."""
    k = int(grazing.data["segment"])
    new = signature_after_grazing(problem.signature, k)
    taus = problem.durations(grazing.u)
    K = problem.K
    after = (k + 1) % K
    if len(new.regions) == 1:
        starts, durations = [problem.profile(grazing.u, after)[0]], [taus.sum()]
    else:
        keep = [i for i in range(K) if i not in (k, after)]
        starts = [problem.profile(grazing.u, i)[0] for i in keep]
        durations = [taus[i] + (taus[after] if i == (k - 1) % K else 0.0) for i in keep]
    profiles = sampled_profiles(sim, np.array(starts), new, durations, intervals, problem.ncol)
    params = {name: grazing.params[name] for name in problem.model.params}
    child = SegmentedOrbitProblem(
        problem.model, new, problem.parameters[0], params, profiles, durations, problem.ncol
    )
    # the family may be vertical (a linear centre): its start fixed by its amplitude, just inside
    direction = amplitude_direction(child, child.u0)
    return corrected_start(child, direction, child.u0 - GRAZING_OFFSET * direction)


MAX_FAMILIES = 8  # families of one start (its own and those past its grazings), at the most


def segmented_branches(
    pmodel: PiecewiseModel,
    param: str,
    span: tuple[float, float],
    params: Mapping[str, float],
    starts: Sequence[Mapping[str, Any]],
    switch: bool = True,
    settings: Settings | None = None,
    intervals: int = 20,
    ncol: int = 4,
) -> list[Branch]:
    """The families of segmented orbits in ``param`` over ``span`` through the orbits that
    simulations settle on: for each start ``{"state": y0, "t_end": T}``, the periodic orbit near the
    event-driven run from ``y0`` at ``params`` after ``T`` (its signature detected there), its family
    (:func:`continue_segmented`, each half ending at a grazing or at ``span``'s end) and, with
    ``switch``, the family of the new signature past each located grazing where a segment vanished
    (:func:`switch_at_grazing`, its ``parent`` the grazing point), each grazing switched at once.
    Branch ids run from 0; a signal stops it with the branches traced so far (the last interrupted).
    """
    branches: list[Branch] = []
    with interrupt.partial():
        for start in starts:
            sim = EventDrivenSimulator(pmodel, params)
            orbit = periodic_orbit(pmodel, params, start["state"], transient=start["t_end"], simulator=sim)
            problem = problem_from_orbit(sim, orbit, param, intervals, ncol)
            _trace_families(problem, span, settings, switch, intervals, branches)
            if interrupt.stopping(branches):
                break
    return branches


def _trace_families(
    problem: SegmentedOrbitProblem,
    span: tuple[float, float],
    settings: Settings | None,
    switch: bool,
    intervals: int,
    branches: list[Branch],
) -> None:
    """``problem``'s family and (with ``switch``) those past its grazings, appended to ``branches``."""
    pending: list[tuple[SegmentedOrbitProblem, tuple[int, int] | None]] = [(problem, None)]
    switched: set[tuple[Signature, float]] = set()
    param = problem.parameters[0]
    for _ in range(MAX_FAMILIES):
        if not pending:
            return
        problem, parent = pending.pop(0)
        bounds = {problem.parameter_index: span}
        # past a grazing the family may be vertical (a linear centre): oriented by its amplitude
        direction = None if parent is None else amplitude_direction(problem, problem.u0)
        branch = continue_segmented(problem, settings=settings, bounds=bounds, direction=direction)
        branch.id, branch.parent = len(branches), parent
        branch.notes.append(f"signature {_signature_text(problem)}")
        branches.append(branch)
        if interrupt.stopping([branch]):
            return
        for k, sp in enumerate(branch.special):
            key = (problem.signature, round(sp.params[param], 8))
            if not (switch and _switchable(sp)) or key in switched:
                continue
            new = switch_at_grazing(problem, sp, EventDrivenSimulator(problem.model, sp.params), intervals)
            switched |= {key, (new.signature, key[1])}  # the child's family does not switch back
            pending.append((new, (branch.id, k)))


def amplitude_direction(problem: SegmentedOrbitProblem, u: np.ndarray) -> np.ndarray:
    """The direction in the unknowns that grows the orbit ``u`` about its mean state (its node states
    less their mean; durations and parameter unchanged): it orients a family whose parameter stays
    put, which the parameter's direction cannot."""
    direction = np.zeros(problem.n_unknowns)
    z = u[: problem.tau_index].reshape(-1, problem.n)
    direction[: problem.tau_index] = (z - z.mean(axis=0)).ravel()
    return direction


def _switchable(sp: SpecialPoint) -> bool:
    """A located grazing where a segment vanished (the only kind :func:`switch_at_grazing` takes)."""
    return sp.type == "GR" and sp.data.get("grazing") == "vanishing segment" and bool(sp.data.get("located"))


def _signature_text(problem: SegmentedOrbitProblem) -> str:
    """``inside -upper-> above -upper->`` : the regions with the surface ending each segment."""
    pairs = zip(problem.signature.regions, problem.signature.surfaces, strict=True)
    return " ".join(f"{region} -{surface or 'no crossing'}->" for region, surface in pairs)
