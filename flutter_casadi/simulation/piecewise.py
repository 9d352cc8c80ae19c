"""Event-driven simulation of piecewise-smooth models, and their periodic orbits by shooting.

Each stretch of the run integrates one region's smooth field with scipy's ``solve_ivp`` (``DOP853`` by
default, to ``rtol``/``atol``), with a terminal event on every surface bounding the region, crossed
outward (``h`` leaving the region's sign). At the event the run restarts from the located state in
the region across that surface. The result is a :class:`PiecewiseTrajectory`: the segments with their
regions, and the crossings between them.

A periodic orbit (:func:`periodic_orbit`) is a fixed point of the Poincare map on a switching surface
crossed in one direction: Newton on ``P(y) - y`` over the surface's free coordinates (Jacobian by
central differences of the event-located flow), from a state the transient has brought near it. The
orbit's *signature* is the sequence of regions of its segments, from that crossing on.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import ConvergenceError, InputError
from ..model.piecewise import PiecewiseModel
from .integrate import fast_callables

MAX_CROSSINGS = 100_000


@dataclass
class Segment:
    """A stretch of the run in one region: samples ``t`` ``(M,)``, ``y`` ``(M, n)``."""

    region: str
    t: np.ndarray
    y: np.ndarray


@dataclass
class Crossing:
    """The run crossed ``surface`` at time ``t`` in state ``y``, from region ``before`` to ``after``."""

    t: float
    y: np.ndarray
    surface: str
    before: str
    after: str


@dataclass
class PiecewiseTrajectory:
    """The segments of an event-driven run and the crossings that end all but the last."""

    segments: list[Segment]
    crossings: list[Crossing]

    @property
    def t(self) -> np.ndarray:
        return np.concatenate([s.t for s in self.segments])

    @property
    def y(self) -> np.ndarray:
        return np.vstack([s.y for s in self.segments])

    @property
    def end(self) -> np.ndarray:
        """The state at the end of the run."""
        return self.segments[-1].y[-1]


@dataclass
class PiecewiseOrbit:
    """A periodic orbit of a piecewise-smooth model from simulation.

    Attributes:
        params: every parameter's value.
        state: the state at ``t = 0``, on ``surfaces[-1]`` (the crossing that starts the first segment).
        period: the period.
        regions: the signature: the region of each segment, in order.
        surfaces: the surface crossed at the end of each segment (the last one closes the orbit).
        durations: each segment's duration (they add up to ``period``).
        crossing_states: the state at the end of each segment.
        closure: ``|P(y) - y|`` at the converged fixed point.
        extremes: ``{state: (min, max)}`` over the orbit, on request.
    """

    params: dict[str, float]
    state: np.ndarray
    period: float
    regions: tuple[str, ...]
    surfaces: tuple[str, ...]
    durations: np.ndarray
    crossing_states: np.ndarray
    closure: float
    extremes: dict[str, tuple[float, float]] = field(default_factory=dict)


class EventDrivenSimulator:
    """The event-located flow of a :class:`PiecewiseModel` at fixed parameters (region fields bound once)."""

    def __init__(
        self,
        pmodel: PiecewiseModel,
        params: Mapping[str, float] | None = None,
        method: str = "DOP853",
        rtol: float = 1e-12,
        atol: float = 1e-15,
        generated_c: bool = True,
    ):
        self.model, self.method, self.rtol, self.atol = pmodel, method, rtol, atol
        self.p = pmodel.parameter_vector(params)
        self.params = dict(pmodel.params) | dict(params or {})
        self.fields = {r.name: fast_callables(r.model, self.p, generated_c) for r in pmodel.regions}
        h = pmodel.surface_values(np.zeros(pmodel.n_states), self.p)
        self.surface_rows = {  # h_s(y) = y[index] + offset
            s.name: (pmodel.states.index(s.state), float(h[k])) for k, s in enumerate(pmodel.surfaces)
        }

    def _events(self, region: str) -> list:
        events = []
        for name in self.model.boundaries(region):
            index, offset = self.surface_rows[name]
            sign = self.model.region(region).signs[name]

            def leave(_t, y, index=index, offset=offset):
                return y[index] + offset

            leave.terminal, leave.direction, leave.surface = True, -float(sign), name
            events.append(leave)
        return events

    def run(
        self,
        y0: Sequence[float],
        t_span: tuple[float, float],
        region: str | None = None,
        max_crossings: int | None = None,
        extra_events: Sequence = (),
    ) -> PiecewiseTrajectory:
        """Integrate from ``y0`` over ``t_span``, in ``region`` first (default: the region of ``y0``),
        until the end of the span or ``max_crossings`` crossings. ``extra_events`` are non-terminal
        ``solve_ivp`` events ``g(t, y, region)``; their times and states are in each segment's
        ``events`` list (attribute ``found`` of the segment)."""
        y = np.asarray(y0, dtype=float)
        if y.shape != (self.model.n_states,):
            raise InputError(f"initial state needs {self.model.n_states} values")
        region = region or self.model.region_of(y, self.p)
        t, t_end = map(float, t_span)
        segments, crossings = [], []
        limit = MAX_CROSSINGS if max_crossings is None else max_crossings
        while True:
            rhs, _ = self.fields[region]
            events = self._events(region)
            extras = [_bound(g, region) for g in extra_events]
            sol = solve_ivp(
                rhs, (t, t_end), y, method=self.method, rtol=self.rtol, atol=self.atol,
                events=[*events, *extras] or None,
            )  # fmt: skip
            if sol.status < 0:
                raise ConvergenceError(f"time integration failed at t = {sol.t[-1]:.6g}: {sol.message}")
            segment = Segment(region, sol.t, sol.y.T)
            segment.found = [
                (sol.t_events[len(events) + k], sol.y_events[len(events) + k]) for k in range(len(extras))
            ]
            segments.append(segment)
            hit = [k for k, e in enumerate(events) if sol.t_events[k].size]
            if sol.status != 1 or not hit:
                break
            k = hit[0]
            t, y = float(sol.t_events[k][0]), sol.y_events[k][0].copy()
            after = self.model.neighbour(region, events[k].surface)
            crossings.append(Crossing(t, y, events[k].surface, region, after))
            region = after
            if len(crossings) >= limit:
                break
        return PiecewiseTrajectory(segments, crossings)

    def flow(self, y0: Sequence[float], duration: float, region: str | None = None) -> np.ndarray:
        """The state ``duration`` after ``y0`` (the time-``duration`` map of the event-located flow)."""
        return self.run(y0, (0.0, duration), region).end

    def return_map(
        self, y0: Sequence[float], surface: str, direction: int, region: str
    ) -> tuple[np.ndarray, list[Crossing]]:
        """The next crossing of ``surface`` in ``direction`` (the sign ``h`` takes after it) from ``y0``
        (starting in ``region``), and every crossing up to it."""
        y, t, region_now, passed = np.asarray(y0, float), 0.0, region, []
        while len(passed) < MAX_CROSSINGS:
            run = self.run(y, (t, t + 1e3), region_now, max_crossings=1)
            if not run.crossings:
                raise ConvergenceError(f"no crossing of {surface!r} within 1000 time units")
            c = run.crossings[0]
            passed.append(c)
            y, t, region_now = c.y, c.t, c.after
            if c.surface == surface and self.model.region(c.after).signs[surface] == direction:
                return y, passed
        raise ConvergenceError("too many crossings before the section")


def _bound(g, region: str):
    """``g(t, y, region)`` as a ``solve_ivp`` event of the segment in ``region``."""

    def event(t, y):
        return g(t, y, region)

    event.terminal, event.direction = False, getattr(g, "direction", 0.0)
    return event


def periodic_orbit(
    pmodel: PiecewiseModel,
    params: Mapping[str, float] | None,
    y0: Sequence[float],
    transient: float = 0.0,
    surface: str | None = None,
    direction: int = -1,
    tol: float = 1e-12,
    max_iter: int = 20,
    extremes: Sequence[str] = (),
    simulator: EventDrivenSimulator | None = None,
) -> PiecewiseOrbit:
    """The periodic orbit near the run from ``y0`` after ``transient``: the fixed point of the
    Poincare map on ``surface`` (default: the first one the run crosses after the transient) crossed
    into the side where ``h`` has sign ``direction``. Newton to ``|P(y) - y| <= tol`` (relative to
    ``|y|``). ``extremes``: state names whose min and max over the orbit are returned (by event
    location on their derivative). Raises :class:`ConvergenceError` if Newton fails."""
    sim = simulator or EventDrivenSimulator(pmodel, params)
    y = np.asarray(y0, dtype=float)
    if transient > 0:
        y = sim.flow(y, transient)
    region = pmodel.region_of(y, sim.p)
    if surface is None:
        run = sim.run(y, (0.0, 1e3), region, max_crossings=1)
        if not run.crossings:
            raise ConvergenceError("the run crosses no switching surface: not a piecewise orbit")
        surface = run.crossings[0].surface
    y, _ = sim.return_map(y, surface, direction, region)
    index = pmodel.states.index(pmodel.surface(surface).state)
    free = [k for k in range(pmodel.n_states) if k != index]
    start = next(
        r.name
        for r in pmodel.regions
        if r.signs[surface] == direction and surface in pmodel.boundaries(r.name)
    )
    scale = np.maximum(np.abs(y), 1e-3 * np.max(np.abs(y)))
    for _ in range(max_iter):
        image, _ = sim.return_map(y, surface, direction, start)
        residual = image - y
        if np.linalg.norm(residual) <= tol * np.linalg.norm(y):
            break
        J = np.zeros((len(free), len(free)))
        for j, k in enumerate(free):
            step = 1e-6 * scale[k]
            plus, minus = y.copy(), y.copy()
            plus[k] += step
            minus[k] -= step
            J[:, j] = (
                sim.return_map(plus, surface, direction, start)[0]
                - sim.return_map(minus, surface, direction, start)[0]
            )[free] / (2 * step)
        y[free] -= np.linalg.solve(J - np.eye(len(free)), residual[free])
    else:
        raise ConvergenceError(f"Poincare map: no fixed point to {tol:g} in {max_iter} Newton steps")
    image, crossings = sim.return_map(y, surface, direction, start)
    times = np.array([c.t for c in crossings])
    orbit = PiecewiseOrbit(
        params=sim.params,
        state=image,
        period=float(times[-1]),
        regions=tuple(c.before for c in crossings),
        surfaces=tuple(c.surface for c in crossings),
        durations=np.diff(np.concatenate([[0.0], times])),
        crossing_states=np.array([c.y for c in crossings]),
        closure=float(np.linalg.norm(image - y)),
    )
    orbit.extremes = {name: orbit_extremes(sim, orbit, name) for name in extremes}
    return orbit


def orbit_extremes(sim: EventDrivenSimulator, orbit: PiecewiseOrbit, state: str) -> tuple[float, float]:
    """``(min, max)`` of ``state`` over one period of ``orbit``: the values where its derivative
    vanishes (located as events on each region's ``f[state]``) and at the segment ends."""
    k = sim.model.states.index(state)

    def rate(_t, y, region):
        return sim.fields[region][0](0.0, y)[k]

    run = sim.run(orbit.state, (0.0, orbit.period), orbit.regions[0], extra_events=[rate])
    values = [orbit.state[k], *(c.y[k] for c in run.crossings)]
    for segment in run.segments:
        for _, ys in segment.found:
            values.extend(np.asarray(ys).reshape(-1, sim.model.n_states)[:, k])
    return float(np.min(values)), float(np.max(values))
