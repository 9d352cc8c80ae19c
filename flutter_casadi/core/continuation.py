"""Pseudo-arclength continuation of ``G(u) = 0``, ``G: R^(n+1) -> R^n``: the one engine.

Each step (Keller's method, as AUTO-07p takes it):

1. tangent ``t`` solves ``[G_u(u); (W t_prev)^T] t = [0; 1]``, normalised ``t^T W t = 1``;
2. predictor ``u_pred = u + ds t``;
3. corrector solves ``G(u) = 0``, ``(W t)^T (u - u_pred) = 0`` by Newton (exact sparse Jacobian);
   if Newton fails, by IPOPT as ``min |u - u_pred|_W^2  s.t.  G(u) = 0`` (the closest solution);
4. step control: ``ds`` grows after quick convergence (up to ``ds_max``, or a tenth of the solution's
   size where that is larger: scale-free steps on large solutions), halves after a failure, a turn of the
   tangent above ``max_turn`` or a correction farther than ``max_correction`` steps from the
   predictor (Newton has jumped to another part of the solution set); below ``ds_min`` the branch
   stops, saying where and why;
5. test functions (the problem's, plus ``BP``-style determinant signs the engine supplies) are
   compared between accepted points; each sign change is located by the problem's defining
   system, and the located point is inserted into the branch as a special point.

The engine knows nothing of what ``u`` means: problems supply residual, output and tests
(:class:`~flutter_casadi.core.problem.ContinuationProblem`); its hook ``end_of_branch(u)`` ends the
branch at a corrected point it gives a :class:`~flutter_casadi.core.branch.Stop` for (that point is
not accepted: an orbit family's period blow-up, say); its hook ``bound_excess(u)`` ends it on a
bound of a function of the solution (an orbit's amplitude), located as the bounds of unknowns are.
Every end has a named :class:`~flutter_casadi.core.branch.StopReason`. SIGINT or SIGTERM ends the
branch cleanly with every point kept (``interrupted``, :mod:`flutter_casadi.core.interrupt`).
:func:`continue_branch` with ``both_ways`` traces a branch both ways from a point and joins the halves.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from contextlib import suppress
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..errors import ConvergenceError, ToleranceError
from . import interrupt
from .branch import Branch, SpecialPoint, Stop, StopReason, join_opposite
from .newton import newton
from .problem import ContinuationProblem, Event
from .sparse import determinant_sign, factorize

corrector_calls = {"newton": 0, "ipopt": 0}  # corrector calls of this process by solver (benchmarks read it)


@dataclass
class Settings:
    """Step control and solver tolerances of the continuation (AUTO's DS, DSMIN, DSMAX, NMX, ...)."""

    ds: float = 1e-2
    ds_min: float = 1e-9
    ds_max: float = 5e-2
    max_steps: int = 2000
    newton_tol: float = 1e-10  # corrector residual, scaled by the size of its terms (see newton)
    step_tol: float = 1e-8  # corrector Newton step, relative; the error after it is its square
    newton_max_iter: int = 8
    fast_iterations: int = 3  # converged in at most this many: grow the step
    growth: float = 1.5
    max_turn: float = 0.35  # radians between consecutive tangents
    max_correction: float = 10.0  # steps: a corrector landing farther from the predictor has jumped
    corrector: str = "auto"  # "newton", "ipopt", or "auto" (Newton; IPOPT as the last resort)
    event_floor: float = 1e-9  # sign changes of tests smaller than this at both ends are noise
    locate_events: bool = True
    divergence: float = 1e6  # a branch whose unknowns (but its parameters) grow this many times ends
    relative_step: float = 0.1  # steps may also reach this fraction of the solution's size (0: ds_max only)

    @classmethod
    def for_span(cls, span: float, first: float = 100, largest: float = 40, **fields) -> Settings:
        """Steps scaled to a range of width ``span``: ``ds = span / first``, ``ds_max = span / largest``."""
        return cls(**{"ds": span / first, "ds_max": span / largest, **fields})


REFINE_AFTER = 4  # corrector failures at one point (the step halved each time) before refining the problem
IPOPT_SOLVERS_KEPT = 2  # IPOPT correctors kept for reuse (each holds an exact Hessian: hundreds of MB)
LOCATE_ITERATIONS = 12  # Newton on a test's trial point: from the chord it converges in 3 to 5, or not at all
_IPOPT_SOLVERS: dict = {}  # by (problem structure, unknowns, tolerance), least recently used first


@dataclass
class Mark:
    """A user point (UZ): where unknown ``index`` equals ``value``."""

    index: int
    value: float
    label: str = "UZ"


@dataclass
class _State:
    u: np.ndarray
    t: np.ndarray
    s: float
    tests: dict[str, float] = field(default_factory=dict)
    det_sign: float | None = None  # sign det [G_u; (W t)^T], from the tangent's factorisation
    baseline: dict[str, float] | None = None  # the tests the next point compares with, if resized here


def continue_branch(
    problem: ContinuationProblem,
    u0: np.ndarray,
    direction: np.ndarray | None = None,
    settings: Settings | None = None,
    bounds: dict[int, tuple[float, float]] | None = None,
    marks: Sequence[Mark] = (),
    exact_tangent: bool = False,
    progress: str | None = None,
    both_ways: bool = False,
) -> Branch:
    """Follow the solution curve of ``problem`` through the solution ``u0``.

    ``direction`` orients the first tangent (default: increasing continuation parameter); with
    ``exact_tangent`` it *is* the first tangent (branch switching, where ``G_u`` has a 2-d kernel).
    ``bounds`` maps unknown indices to ``(lo, hi)``: leaving them ends the branch at an EP located
    on the bound. ``marks`` are user points (UZ). ``progress`` is the label of a progress bar shown
    only on a terminal. With ``both_ways`` the branch is followed along ``-direction``, then
    ``+direction``, ``problem.restart()`` before each half returning the problem to its start, and
    the halves are joined (:func:`trace_both_ways`).
    """
    if direction is None:
        direction = np.zeros(problem.n_unknowns)
        direction[problem.parameter_index] = 1.0
    if both_ways:

        def half(sign: float) -> Branch:
            problem.restart()
            return continue_branch(
                problem,
                u0,
                sign * np.asarray(direction, float),
                settings,
                bounds,
                marks,
                exact_tangent,
                progress,
            )

        return trace_both_ways(half)
    settings = settings or Settings()
    bounds = {_keyed(problem, index): box for index, box in (bounds or {}).items()}
    marks = [(_keyed(problem, mark.index), mark) for mark in marks]
    branch = Branch(
        kind=problem.kind,
        parameters=list(problem.parameters),
        params=dict(problem.params),
        state_names=list(problem.state_names),
    )
    # references (phase, mesh, ...) from u0; a resized problem carries u0 and the direction over
    u0, direction = problem.accept(np.array(u0, float), np.asarray(direction, float))
    w = problem.weights()
    t0, sign0 = (
        (direction / _wnorm(direction, w), None) if exact_tangent else _tangent(problem, u0, direction, w)
    )
    state = _State(u=u0, t=t0, s=0.0, det_sign=sign0)
    limit = settings.divergence * (1.0 + problem.size(u0))
    _accept(problem, branch, state, settings, accepted=True)
    w = problem.weights()
    branch.special.append(_special(problem, Event("EP", state.u, True), 0, branch))
    for key, mark in marks:  # a user point at the start itself
        if abs(u0[_resolve(problem, key)] - mark.value) <= 1e-12 * (1 + abs(mark.value)):
            branch.special.append(_special(problem, Event(mark.label, u0, True), 0, branch))

    ds = settings.ds
    bar = _progress_bar(progress, settings.max_steps)
    step = halvings = 0
    try:
        while step < settings.max_steps:
            interrupt.check()
            try:
                branch.counters["corrector_calls"] += 1
                u_new, iters = _correct(problem, state, ds, w, settings, branch.counters)
                t_new, sign = _tangent(problem, u_new, state.t, w)
                if _angle(state.t, t_new, w) > settings.max_turn:
                    raise ConvergenceError(f"tangent turned by more than {settings.max_turn} rad")
            except ConvergenceError as exc:
                interrupt.check()  # an interrupt a library turned into a failure
                branch.counters["rejected_steps"] += 1
                ds *= 0.5
                halvings += 1
                if halvings == REFINE_AFTER:  # not the step alone, maybe the discretisation: refine it
                    refined = problem.refine(state.u, state.t)
                    if refined is not None:
                        state.u, state.t = refined
                        w = problem.weights()
                        if problem.test_names:
                            _rebase(problem, state, branch.points[-1])
                        branch.counters["refinements"] += 1
                        ds *= 2.0 ** (REFINE_AFTER - 1)
                        continue
                if ds < settings.ds_min:
                    branch.end(
                        StopReason.CORRECTOR_FAILED,
                        f"corrector failed at {_where(problem, state.u)} with step below "
                        f"ds_min = {settings.ds_min:g}: {exc}",
                    )
                    break
                continue
            step += 1
            halvings = 0
            previous = state
            state = _State(u=u_new, t=t_new, s=previous.s + abs(ds), det_sign=sign)
            stop = problem.end_of_branch(state.u)
            if stop is not None:
                branch.end(stop.reason, f"stopped at {_where(problem, state.u)}: {stop.message}")
                break
            crossing = problem.bound_excess(state.u)
            if crossing is not None:
                _end_on_bound(problem, previous, state, crossing, settings, branch, marks)
                break
            if problem.size(state.u) > limit:
                branch.end(
                    StopReason.DIVERGED,
                    f"diverged at {_where(problem, state.u)}: the solution grew {settings.divergence:g} "
                    "times past its size at the start",
                )
                break
            stop = _crossed_bound(problem, previous, state, bounds, settings, branch, marks)
            if stop is not None:
                break
            if not _accepted(problem, branch, state, settings):
                break
            w = problem.weights()
            start = problem.on_current(branch.points[0])
            closed = state.s > 4 * abs(ds) and _wnorm(state.u - start, w) < 0.5 * abs(ds)
            _detect(
                problem, branch, previous, state, settings, marks, first_step=(step == 1 and exact_tangent)
            )
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(
                    f"{problem.parameters[0]}={state.u[problem.parameter_index]:.6g} ds={ds:.2g}"
                )
            if closed:
                branch.end(StopReason.CLOSED_LOOP, "closed loop: the branch returned to its start")
                break
            if iters <= settings.fast_iterations:
                ds = np.sign(ds) * min(
                    abs(ds) * settings.growth,
                    max(settings.ds_max, settings.relative_step * problem.size(state.u)),
                )
        else:
            branch.end(
                StopReason.MAX_STEPS,
                f"maximum number of steps ({settings.max_steps}) reached at {_where(problem, state.u)}",
            )
    except (KeyboardInterrupt, Exception) as exc:  # an error a signal caused in a library is the signal
        if not interrupt.is_stop(exc):
            raise
        branch.end(
            StopReason.INTERRUPTED, f"interrupted at {_where(problem, problem.on_current(branch.points[-1]))}"
        )
    finally:
        if bar is not None:
            bar.close()
    if branch.special[-1].index != branch.n_points - 1 or branch.special[-1].type != "EP":
        branch.special.append(
            _special(
                problem, Event("EP", problem.on_current(branch.points[-1]), True), branch.n_points - 1, branch
            )
        )
    return branch


def trace_both_ways(half: Callable[[float], Branch]) -> Branch:
    """One branch from two halves traced from the same start: ``half(-1.0)`` backward, then
    ``half(+1.0)`` forward, joined (:func:`~flutter_casadi.core.branch.join_opposite`). After an
    interrupted first half, or one that closed the loop, the second is not traced."""
    backward = half(-1.0)
    if interrupt.stopping([backward]):
        return join_opposite(
            backward, _unstarted(backward, Stop(StopReason.INTERRUPTED, "interrupted before this half began"))
        )
    if backward.stops[-1].reason is StopReason.CLOSED_LOOP:  # the forward half would run the loop again
        why = "closed loop: the other half returned to the start, and this one is that loop run back"
        return join_opposite(backward, _unstarted(backward, Stop(StopReason.CLOSED_LOOP, why)))
    return join_opposite(backward, half(1.0))


def _unstarted(branch: Branch, stop: Stop) -> Branch:
    """The forward half not traced (``stop`` says why): the shared start point alone."""
    half = Branch(branch.kind, branch.parameters, branch.params, branch.state_names)
    half.points, half.special = branch.points[:1], [s for s in branch.special if s.index == 0]
    half.stops = [stop]
    return half


def _keyed(problem: ContinuationProblem, index: int) -> int | tuple[str, int]:
    """An unknown's index as the engine keeps it: a free parameter's as its rank among them (its index
    moves when the problem resizes its unknowns, a remeshed orbit family), any other as it is."""
    indices = problem.parameter_indices
    return ("parameter", indices.index(index)) if index in indices else index


def _resolve(problem: ContinuationProblem, key: int | tuple[str, int]) -> int:
    """The index in the problem's current unknowns of a :func:`_keyed` unknown."""
    return problem.parameter_indices[key[1]] if isinstance(key, tuple) else key


def _where(problem: ContinuationProblem, u: np.ndarray) -> str:
    """``NAME = value`` of the continuation parameter at ``u``, for messages."""
    index = problem.parameter_index
    return f"{problem.parameters[0]} = {problem.report_value(index, u[index]):.10g}"


# --- predictor and corrector ---------------------------------------------------------------
def _wnorm(v: np.ndarray, w: np.ndarray) -> float:
    return float(np.sqrt(np.sum(w * v * v)))


def _angle(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> float:
    c = np.sum(w * a * b) / (_wnorm(a, w) * _wnorm(b, w))
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def tangent_at(problem: ContinuationProblem, u: np.ndarray, along: np.ndarray) -> np.ndarray:
    """The unit tangent of ``problem``'s curve at its solution ``u``, oriented along ``along``:
    ``[G_u; (W along)^T] t = [0; 1]``, ``t^T W t = 1`` (a problem that moves its point onto a new
    discretisation in ``accept`` takes its tangent there with it; :class:`ConvergenceError` where the
    bordered Jacobian is singular)."""
    return _tangent(problem, u, along, problem.weights())[0]


def _tangent(
    problem: ContinuationProblem, u: np.ndarray, t_prev: np.ndarray, w: np.ndarray
) -> tuple[np.ndarray, float]:
    """The unit tangent at ``u`` oriented along ``t_prev``: ``[G_u; (W t_prev)^T] t = [0; 1]``, and
    ``sign det [G_u; (W t)^T]``, which is that of the matrix factorised (``t`` is ``G_u``'s kernel and
    ``t_prev^T W t > 0``, so both bordering rows have a positive component along it).

    (The corrector's last factorisation, at the previous Newton iterate, is not reused: where the
    vector field has sharp corners ``G_u`` changes by percents within the step tolerance, and the
    perturbed tangents cost more rejected steps than the factorisation saves.)
    """
    rhs = np.zeros(problem.n_unknowns)
    rhs[-1] = 1.0
    try:
        J = problem.bordered_jacobian(u, w * t_prev)
        solve, sign = factorize(J, with_sign=True, **problem.lu_options)
        t = solve(rhs)
    except (RuntimeError, ValueError) as exc:
        raise ConvergenceError(f"tangent: singular bordered Jacobian ({exc})") from None
    t = t / _wnorm(t, w)
    return (t if np.sum(w * t * t_prev) >= 0 else -t), sign


def _correct(
    problem: ContinuationProblem,
    state: _State,
    ds: float,
    w: np.ndarray,
    settings: Settings,
    counters: dict[str, int] | None = None,
) -> tuple[np.ndarray, int]:
    """Corrector from ``u_pred = u + ds t``; returns the solution and the iterations taken.

    With ``corrector="auto"``, Newton; IPOPT only as the last resort, where Newton failed with the
    step at its smallest (one more halving would end the branch), and only for problems small
    enough (:attr:`ContinuationProblem.ipopt_fallback`; ``counters["ipopt_fallbacks"]`` counts them).
    """
    u_pred = state.u + ds * state.t
    wt = w * state.t
    if settings.corrector == "ipopt":
        corrector_calls["ipopt"] += 1
        return _ipopt_corrector(problem, u_pred, w, wt, settings), settings.newton_max_iter
    corrector_calls["newton"] += 1
    try:
        system = arclength_system(problem, wt, u_pred)
        result = newton(
            system,
            u_pred,
            residual_tol=settings.newton_tol,
            step_tol=settings.step_tol,
            max_iter=settings.newton_max_iter,
            what="corrector",
            residual=system.residual,
            lu_options=problem.lu_options,
        )
        moved = _wnorm(result.x - u_pred, w)
        if moved > settings.max_correction * abs(ds):
            raise ConvergenceError(f"corrector jumped {moved / abs(ds):.3g} steps from the predictor")
        return _admissible(problem, result.x), result.iterations
    except ConvergenceError:
        last_resort = 0.5 * abs(ds) < settings.ds_min
        if not (settings.corrector == "auto" and last_resort and problem.ipopt_fallback):
            raise
    if counters is not None:
        counters["ipopt_fallbacks"] += 1
    corrector_calls["ipopt"] += 1
    return _admissible(problem, _ipopt_corrector(problem, u_pred, w, wt, settings)), settings.newton_max_iter


def _admissible(problem: ContinuationProblem, u: np.ndarray) -> np.ndarray:
    """``u``, or :class:`ConvergenceError` with the problem's reason where it is inadmissible."""
    why = problem.inadmissible(u)
    if why is not None:
        raise ConvergenceError(f"corrector left the branch: {why}")
    return u


def arclength_system(problem: ContinuationProblem, row: np.ndarray, u_pred: np.ndarray):
    """``u -> ([G(u); row.(u - u_pred)], [G_u(u); row^T])``: the square corrector system for :func:`newton`.

    The Jacobian is the problem's own ``G_u`` bordered by ``row``; a problem with a structured
    Jacobian (collocation blocks) supplies it through :meth:`ContinuationProblem.G_u`. The
    function's attribute ``residual`` evaluates ``H`` alone (``newton(..., residual=...)``).
    """

    def residual(u: np.ndarray) -> np.ndarray:
        return np.append(problem.G(u), row @ (u - u_pred))

    def system(u: np.ndarray) -> tuple[np.ndarray, sp.csc_matrix]:
        return residual(u), problem.bordered_jacobian(u, row)

    system.residual = residual
    return system


def _ipopt_corrector(
    problem: ContinuationProblem, u_pred: np.ndarray, w: np.ndarray, wt: np.ndarray, settings: Settings
) -> np.ndarray:
    """``min 1/2 |u - u_pred|_W^2  s.t.  G(u) = 0`` by IPOPT (exact Hessian), polished by Newton."""
    shared = problem.structure is not None  # else the problem's own, kept on it
    key = (problem.structure, problem.n_unknowns, settings.newton_tol)
    own = problem.__dict__.setdefault("_ipopt_correctors", {})
    solver = _IPOPT_SOLVERS.pop(key, None) if shared else own.get(key)
    if solver is None:
        sym, n1 = problem.symbol_type, problem.n_unknowns
        u, up, ww = sym.sym("u", n1), sym.sym("up", n1), sym.sym("w", n1)
        data = sym.sym("data", problem.residual.size1_in(1))
        nlp = {
            "x": u,
            "p": ca.vertcat(up, ww, data),
            "f": 0.5 * ca.sum1(ww * (u - up) ** 2),
            "g": problem.residual(u, data),
        }
        opts = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.tol": settings.newton_tol,
            "ipopt.sb": "yes",
        }
        solver = interrupt.interruptible(ca.nlpsol, "corrector", "ipopt", nlp, opts)  # C++, seconds
    if shared:  # reused by every problem of the same structure, the most recent kept
        _IPOPT_SOLVERS[key] = solver
        while len(_IPOPT_SOLVERS) > IPOPT_SOLVERS_KEPT:
            _IPOPT_SOLVERS.pop(next(iter(_IPOPT_SOLVERS)))
    else:
        own[key] = solver
    sol = solver(x0=u_pred, p=np.concatenate([u_pred, w, problem.data()]), lbg=0, ubg=0)
    if not solver.stats()["success"]:
        raise ConvergenceError(f"IPOPT corrector: {solver.stats()['return_status']}")
    u = np.asarray(sol["x"]).ravel()
    return newton(
        arclength_system(problem, wt, u), u, settings.newton_tol, settings.newton_tol, what="IPOPT polish"
    ).x


# --- accepted points, events, bounds -------------------------------------------------------
def _accept(
    problem: ContinuationProblem, branch: Branch, state: _State, settings: Settings, accepted=False
) -> None:
    """Hand the point to the problem (remeshing; not if ``accepted`` already: the start), compute its
    output and its test functions."""
    size = problem.n_unknowns
    if not accepted:
        state.u, state.t = problem.accept(state.u, state.t)
    point = problem.point(state.u)
    point.arclength = state.s
    if problem.uses_determinant:
        point.info["augmented_det_sign"] = (
            state.det_sign
            if state.det_sign is not None
            else determinant_sign(problem.bordered_jacobian(state.u, problem.weights() * state.t))
        )
    if problem.test_names:
        state.tests = problem.test_functions(point, state.t)
        point.info["tests"] = state.tests
        if problem.n_unknowns != size:
            _rebase(problem, state, point)
    branch.points.append(point)


def _accepted(problem: ContinuationProblem, branch: Branch, state: _State, settings: Settings) -> bool:
    """:func:`_accept` the point, or end the branch before it where its own output fails
    (POINT_FAILED) or it cannot meet its problem's tolerance (TOLERANCE); whether it was accepted."""
    where = _where(problem, state.u)  # (before the problem may move it onto another mesh)
    try:
        _accept(problem, branch, state, settings)
    except (ConvergenceError, np.linalg.LinAlgError) as exc:
        reason = StopReason.TOLERANCE if isinstance(exc, ToleranceError) else StopReason.POINT_FAILED
        branch.end(reason, f"stopped at {where}: {exc}")
        return False
    return True


def _rebase(problem: ContinuationProblem, state: _State, point) -> None:
    """The tests at ``state`` on the problem's new discretisation (it resized its unknowns there),
    which the next point is compared with: the sign of ``det [G_u; (W t)^T]`` is not comparable
    between systems of different sizes, so it is taken again on the new one."""
    if problem.uses_determinant:
        sign = determinant_sign(problem.bordered_jacobian(state.u, problem.weights() * state.t))
        point = replace(point, info={**point.info, "augmented_det_sign": sign})
    state.baseline = problem.test_functions(point, state.t)


def _detect(
    problem: ContinuationProblem,
    branch: Branch,
    before: _State,
    after: _State,
    settings: Settings,
    marks: Sequence[tuple],
    first_step: bool,
) -> None:
    """Locate every test sign change and mark between two accepted points, in branch order (``before``
    carried onto the discretisation ``after`` was accepted on)."""
    found: list[tuple[float, Event]] = []
    ua, ub = problem.on_current(branch.points[-2]), after.u
    if not first_step:
        for name in problem.test_names:
            a, b = (before.baseline or before.tests).get(name, np.nan), after.tests.get(name, np.nan)
            if not (np.isfinite(a) and np.isfinite(b)) or a * b >= 0:
                continue
            if max(abs(a), abs(b)) < settings.event_floor:
                continue
            theta = a / (a - b)
            guess = ua + theta * (ub - ua)
            event = (
                problem.locate(name, branch.points[-2], branch.points[-1], after.t, guess)
                if settings.locate_events
                else Event(name, guess, False)
            )
            if event is not None:
                found.append((theta, event))
    for key, mark in marks:
        index = _resolve(problem, key)
        a, b = ua[index] - mark.value, ub[index] - mark.value
        on_end = abs(b) <= 1e-12 * (1 + abs(mark.value))  # a mark on a bound: the end point itself
        if a * b < 0 or (on_end and a != 0):
            theta = a / (a - b)
            u = _mark_on_branch(problem, [ua + theta * (ub - ua), *((ua, ub) if theta < 0.5 else (ub, ua))],
                                index, mark.value, settings)  # fmt: skip
            if u is not None:  # a user point is a label, not a reason to end the branch
                found.append((theta, Event(mark.label, u, True)))
    last = branch.points.pop()
    order = [(_along(problem, event.u, ua, ub, theta), event) for theta, event in found]
    for fraction, event in sorted(order, key=lambda item: item[0]):
        point = problem.point(event.u)
        point.arclength = before.s + (after.s - before.s) * min(max(fraction, 0.0), 1.0)
        branch.points.append(point)
        branch.special.append(_special(problem, event, branch.n_points - 1, branch))
    branch.points.append(last)


def _along(
    problem: ContinuationProblem, u: np.ndarray, ua: np.ndarray, ub: np.ndarray, theta: float
) -> float:
    """Where the located point ``u`` lies between ``ua`` and ``ub``: its projection on the chord in the
    problem's weights, ``<W c, u - ua> / <W c, c>`` with ``c = ub - ua`` (``theta``, the test's own
    interpolation, where ``u`` is on another discretisation). Two events in one step are put on the
    branch in this order: their tests' interpolations can disagree with where they were located (a
    torus point just before a sharp fold of cycles)."""
    c = ub - ua
    w = problem.weights()
    if u.shape != c.shape or w.shape != c.shape:
        return theta
    norm = float(np.dot(w * c, c))
    return float(np.dot(w * c, u - ua)) / norm if norm > 0 else theta


def _crossed_bound(
    problem: ContinuationProblem,
    before: _State,
    after: _State,
    bounds: dict,
    settings: Settings,
    branch: Branch,
    marks: Sequence[tuple] = (),
) -> bool | None:
    """If ``after`` left a bound, add the end point on the bound (and the events before it); True."""
    for key, (lo, hi) in bounds.items():
        index = _resolve(problem, key)
        x = after.u[index]
        if lo <= x <= hi:
            continue
        edge = lo if x < lo else hi
        a, b = before.u[index] - edge, x - edge
        theta = a / (a - b) if a != b else 0.0
        reason = StopReason.RANGE_END if index in problem.parameter_indices else StopReason.STATE_BOUND
        if theta <= 0.0:  # the branch started on the bound and leaves the box: end where it is
            branch.end(
                reason,
                f"left the bound {problem.unknown_name(index)} = {problem.report_value(index, edge):g}",
            )
            return True
        bound = f"{problem.unknown_name(index)} = {problem.report_value(index, edge):g}"  # before a new mesh
        try:
            u = _solve_on_plane(problem, before.u + theta * (after.u - before.u), index, edge, settings)
        except ConvergenceError:
            u = before.u + theta * (after.u - before.u)
        end = _State(u=u, t=after.t, s=before.s + theta * (after.s - before.s))
        _end_at(problem, before, end, settings, branch, marks, reason, f"reached the bound {bound}")
        return True
    return None


def _mark_on_branch(
    problem: ContinuationProblem, guesses: Sequence[np.ndarray], index: int, value: float, settings: Settings
) -> np.ndarray | None:
    """The solution with ``u[index] = value`` from the first of ``guesses`` Newton converges from (the
    chord's point, then the nearer and the farther of the two points: on a curve that turns sharply
    between them the chord's point can lie outside Newton's reach), or None."""
    for guess in guesses:
        with suppress(ConvergenceError):
            return _solve_on_plane(problem, guess, index, value, settings)
    return None


def _solve_on_plane(
    problem: ContinuationProblem, guess: np.ndarray, index: int, value: float, settings: Settings
):
    """The solution with ``u[index] = value`` near ``guess`` (Newton on the square system)."""
    row = np.zeros(problem.n_unknowns)
    row[index] = 1.0
    guess = np.array(guess, float)
    guess[index] = value
    return newton(
        arclength_system(problem, row, guess),
        guess,
        residual_tol=settings.newton_tol,
        step_tol=settings.newton_tol,
    ).x


def locate_on_branch(
    problem: ContinuationProblem,
    test,
    ua: np.ndarray,
    ub: np.ndarray,
    tol: float = 1e-12,
    max_iter: int = 60,
    bracket_tol: float = 1e-6,
) -> tuple[np.ndarray, bool] | None:
    """The zero of a scalar ``test(u)`` on the branch between the solutions ``ua`` and ``ub``.

    For tests without a defining system of their own: Illinois regula falsi on the chord
    parameter ``theta`` in ``[0, 1]``, each trial point corrected onto the branch by Newton on the
    hyperplane through ``ua + theta (ub - ua)`` normal to the chord. Returns ``(u, located)``:
    ``located`` when the bracket shrank below ``tol`` or the test vanished on the branch. Where the
    correction itself fails (the problem's Jacobian is singular at the zero, as the Hopf curve's is
    at a Bogdanov-Takens point, where the fold curve crosses it), the zero is interpolated between
    the last bracket ends and ``located`` says whether that bracket was narrower than ``bracket_tol``
    (the interpolation's distance from the branch is of the order of the bracket's length squared).
    ``None`` if the test does not change sign.
    """
    fa, fb = test(ua), test(ub)
    if not (np.isfinite(fa) and np.isfinite(fb)) or fa * fb > 0:
        return None
    chord = ub - ua
    row = problem.weights() * chord
    (t0, f0, u0), (t1, f1, u1) = (0.0, fa, ua), (1.0, fb, ub)
    for _ in range(max_iter):
        theta = (t0 * f1 - t1 * f0) / (f1 - f0)
        guess = ua + theta * chord
        try:
            u = newton(
                arclength_system(problem, row, guess), guess, 1e-11, 1e-12, LOCATE_ITERATIONS, "locate"
            ).x
            f = test(u)
        except ConvergenceError:
            f = np.nan
        if not np.isfinite(f):
            w = f0 / (f0 - f1)
            return u0 + w * (u1 - u0), abs(t1 - t0) < bracket_tol
        if f * f1 < 0:
            (t0, f0, u0) = (t1, f1, u1)
        else:
            f0 /= 2  # Illinois: the retained end's value is halved
        (t1, f1, u1) = (theta, f, u)
        if f == 0 or abs(t1 - t0) < tol:
            return u, True
    return u1, abs(t1 - t0) < bracket_tol


def _end_on_bound(
    problem: ContinuationProblem,
    before: _State,
    after: _State,
    crossing: tuple[Callable[[np.ndarray], float], str],
    settings: Settings,
    branch: Branch,
    marks: Sequence[tuple] = (),
) -> None:
    """End the branch on the bound ``after`` left (``crossing``: the problem's test, zero on the
    bound, and the bound's name), located between ``before`` and ``after`` (:func:`locate_on_branch`),
    with the events before it; where ``before`` is past the bound too, at ``before``."""
    test, name = crossing
    found = locate_on_branch(problem, test, before.u, after.u)
    if found is None:
        branch.end(StopReason.STATE_BOUND, f"stopped at {_where(problem, after.u)}: past the bound {name}")
        return
    u = found[0]
    chord = after.u - before.u
    share = float(np.clip((u - before.u) @ chord / (chord @ chord), 0.0, 1.0)) if chord.any() else 0.0
    end = _State(u=u, t=after.t, s=before.s + share * (after.s - before.s))
    reached = f"reached the bound {name}"
    _end_at(problem, before, end, settings, branch, marks, StopReason.STATE_BOUND, reached)


def _end_at(
    problem: ContinuationProblem,
    before: _State,
    end: _State,
    settings: Settings,
    branch: Branch,
    marks: Sequence[tuple],
    reason: StopReason,
    message: str,
) -> None:
    """Accept ``end`` (a point on a bound, between ``before`` and the step that left it), add the events
    between the two and the end point EP, and end the branch there for ``reason``."""
    if not _accepted(problem, branch, end, settings):
        return
    _detect(problem, branch, before, end, settings, marks, first_step=False)
    last = problem.on_current(branch.points[-1])
    branch.special.append(_special(problem, Event("EP", last, True), branch.n_points - 1, branch))
    branch.end(reason, message)


def _special(problem: ContinuationProblem, event: Event, index: int, branch: Branch) -> SpecialPoint:
    sp_ = problem.special_point(event, index)
    sp_.data.setdefault("located", event.located)
    return sp_


def _progress_bar(label: str | None, total: int):
    """A tqdm bar on an interactive terminal only (never in CI or scripts)."""
    if label is None or not sys.stderr.isatty() or os.environ.get("CI"):
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=label, leave=False, file=sys.stderr, dynamic_ncols=True)
