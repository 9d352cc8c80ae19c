"""Families of segmented (hybrid) periodic orbits: started from a simulated orbit, continued by the
engine both ways, each end cut at its grazing, and continued past a grazing with the new signature.

A family of :class:`~.segmented.SegmentedOrbitProblem` orbits keeps its signature; where a segment's
duration (or an interior distance to a surface) passes zero, the orbit grazes a surface and the
continuation beyond is unphysical. Each half is traced until the first inadmissible point, the
grazing (``GR``) located before it, and cut there: the ``GR`` point is the half's end. At a grazing
where a segment vanished, :func:`signature_after_grazing` drops it and joins its neighbours (the two
crossings merged at the tangency), and :func:`switch_at_grazing` starts the family of the new
signature from the grazing orbit.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.integrate import solve_ivp

from ..core.branch import Branch, SpecialPoint, Stop, StopReason
from ..core.continuation import Settings, continue_branch, trace_both_ways
from ..core.problem import Event
from ..errors import ConvergenceError
from ..simulation.piecewise import EventDrivenSimulator, PiecewiseOrbit
from .segmented import SegmentedOrbitProblem, Signature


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
    return SegmentedOrbitProblem(sim.model, signature, param, orbit.params, profiles, orbit.durations, ncol)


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
    return SegmentedOrbitProblem(
        problem.model, new, problem.parameters[0], params, profiles, durations, problem.ncol
    )
