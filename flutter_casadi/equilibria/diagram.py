"""The one-parameter bifurcation diagram of equilibria: every branch through a start, switched at its
branch points, mirrored for a Z2-symmetric model. The problem itself (unknowns, stability, the test
functions LP, BP, HB and how their zeros are located) is :mod:`.problem`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..core import interrupt
from ..core.branch import Branch, Stop, StopReason
from ..core.continuation import Mark, Settings, continue_branch
from ..core.problem import Event
from ..core.scales import check_scale, to_internal
from ..core.switching import branch_point_directions
from ..errors import ConvergenceError, InputError
from ..model.ode import Model
from .problem import EquilibriumProblem, find_equilibrium


def equilibrium_branches(
    model: Model,
    param: str,
    lo: float,
    hi: float,
    params: Mapping[str, float] | None = None,
    start: Sequence[float] | None = None,
    marks: Sequence[float] = (),
    settings: Settings | None = None,
    switch: bool = True,
    mirror: bool = True,
    state_bound: float | None = None,
    max_branches: int = 8,
    scale: str = "linear",
    progress: bool = False,
) -> list[Branch]:
    """The bifurcation diagram of equilibria in ``param`` over ``[lo, hi]``.

    From the equilibrium nearest ``start`` (default the origin) at the start value of ``param`` (its
    value in ``params``, else the datum), the branch is followed both ways to the ends of the range
    (or, with ``state_bound``, to ``|y_i| = state_bound``; or where it diverges, closes or runs out
    of steps); every LP, BP and HB is located; at each BP the crossing branch is followed too
    (``switch``: its tangent from the algebraic branching equation); for a Z2-symmetric model a
    start off the origin also gives the mirrored branch (``mirror``). ``marks`` are parameter values
    labelled UZ on every branch. ``scale="log"`` continues in ``log10(param)`` (for parameters
    spanning decades).
    """
    params = dict(params or {})
    model.check_param(param)
    for name in params:
        model.check_param(name)
    if not hi > lo:
        raise InputError(f"empty range for {param}: [{lo:g}, {hi:g}] (need LO < HI)")
    p0 = params.get(param, model.params[param])
    if not lo <= p0 <= hi:
        raise InputError(f"start value {param} = {p0:g} is outside the range [{lo:g}, {hi:g}]")
    check_scale(param, scale, lo, hi)
    q_lo, q_hi = to_internal(lo, scale), to_internal(hi, scale)
    settings = settings or Settings.for_span(q_hi - q_lo)
    problem = EquilibriumProblem(model, param, {**params, param: p0}, scale)
    y0 = find_equilibrium(model, problem.params, np.zeros(model.n_states) if start is None else start)
    n = model.n_states
    bounds = {n: (q_lo, q_hi)}
    if state_bound is not None:
        bounds |= {i: (-state_bound, state_bound) for i in range(n)}
    check_scale(param, scale, *marks)
    uz = [Mark(n, to_internal(v, scale)) for v in marks]

    def trace(u0: np.ndarray, direction: np.ndarray, exact: bool, label: str) -> Branch:
        return continue_branch(
            problem, u0, direction, settings, bounds, uz, exact, label if progress else None, both_ways=True
        )

    e = np.zeros(n + 1)
    e[n] = 1.0
    q0 = to_internal(p0, scale)
    starts = [np.concatenate([y0, [q0]])]
    if mirror and np.max(np.abs(y0)) > 1e-12 and model.is_odd(problem.params):
        starts.append(np.concatenate([-y0, [q0]]))
    branches: list[Branch] = []
    with interrupt.partial():  # a signal between branches keeps those traced
        for u0 in starts:
            branches.append(trace(u0, e, False, f"equilibria {len(branches)}"))
            if interrupt.stopping(branches):
                return _numbered(branches)
        seen: list[np.ndarray] = []
        queue = [(b, s) for b in branches for s in b.special_of("BP")] if switch else []
        while queue and len(branches) < max_branches:
            parent, bp = queue.pop(0)
            if not bp.data.get("located") or any(np.allclose(bp.u, s, atol=1e-7) for s in seen):
                continue
            seen.append(bp.u)
            where = f"the BP at {param} = {bp.params[param]:.10g}"
            try:
                direction = branch_point_directions(problem, bp.u, _tangent_at(parent, bp.index))
            except ConvergenceError as exc:
                child = _unstarted(problem, bp.u, f"no branch switching at {where}: {exc}")
            else:
                child = trace(bp.u, direction, True, f"equilibria {len(branches)} (from BP)")
                if child.n_points < 3:
                    child.notes.append(
                        f"the crossing branch at {where} did not continue: {child.stop_reason}"
                    )
            child.parent = (branches.index(parent), parent.special.index(bp))
            branches.append(child)
            if interrupt.stopping(branches):
                break
            queue += [(child, s) for s in child.special_of("BP")]
    return _numbered(branches)


def _tangent_at(branch: Branch, index: int) -> np.ndarray:
    """The secant direction of ``branch`` through point ``index`` (a tangent for branch switching)."""
    lo, hi = max(index - 1, 0), min(index + 1, branch.n_points - 1)
    return branch.points[hi].u - branch.points[lo].u


def _unstarted(problem: EquilibriumProblem, u: np.ndarray, why: str) -> Branch:
    """The branch that could not start at ``u``: the point alone, its end ``not_started``."""
    branch = Branch(problem.kind, list(problem.parameters), dict(problem.params), list(problem.state_names))
    branch.points.append(problem.point(u))
    branch.special.append(problem.special_point(Event("EP", u, True), 0))
    branch.stops = [Stop(StopReason.NOT_STARTED, why)]
    branch.notes.append(why)
    return branch


def _numbered(branches: list[Branch]) -> list[Branch]:
    for i, b in enumerate(branches):
        b.id = i
    return branches
