"""Branches: the computed points of one continuation, their stability and labelled special points.

A :class:`Branch` is what every continuation returns, whatever the problem kind (equilibria,
periodic orbits, two-parameter curves of bifurcations). Each :class:`Point` carries named scalar
``values`` (the continued parameters and, per problem kind, states or ``max_NAME``/``min_NAME``/
``period``), its stability and its spectrum (eigenvalues or Floquet multipliers). Special points
(:class:`SpecialPoint`) are labelled with the field's types:

    EP end point, LP fold, BP branch point, HB Hopf, UZ user point;
    on cycles LPC fold of cycles, PD period doubling, NS torus, BPC branch point of cycles;
    HOM long-period orbit; GR grazing (a piecewise orbit touching a switching surface);
    on two-parameter curves BT, CP, GH, ZH, HH, and on torus (NS) curves the strong resonances
    R1 .. R4 (1:1 .. 1:4).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

SPECIAL_TYPES = (
    "EP", "LP", "BP", "HB", "UZ", "LPC", "PD", "NS", "BPC", "HOM", "GR",
    "BT", "CP", "GH", "ZH", "HH", "R1", "R2", "R3", "R4", "LPNS",
)  # fmt: skip


class StopReason(StrEnum):
    """Why one end of a branch ended: a fixed name (in summary.json) beside the end's message."""

    RANGE_END = "range_end"  # a continued parameter reached the end of its range
    STATE_BOUND = "state_bound"  # a declared bound on a state (or an orbit's extent) was reached
    CLOSED_LOOP = "closed_loop"  # the branch returned to its start
    HOMOCLINIC = "homoclinic"  # the period grew without bound (a long-period orbit, HOM)
    COLLAPSED = "collapsed"  # the orbits shrank onto an equilibrium (a Hopf point)
    DIVERGED = "diverged"  # the solution grew by orders of magnitude beyond the problem's scales
    SPECIAL_POINT = "special_point"  # the curve ended at a codimension-two point it cannot pass
    TOLERANCE = "tolerance"  # an accuracy the branch's points must meet could no longer be met
    MAX_STEPS = "max_steps"
    CORRECTOR_FAILED = "corrector_failed"  # no convergence with the step at its minimum
    POINT_FAILED = "point_failed"  # a corrected point's own output (its spectrum, say) failed
    NOT_STARTED = "not_started"  # the branch could not start (a failed switch at a branch point)
    INTERRUPTED = "interrupted"  # SIGINT or SIGTERM


@dataclass
class Stop:
    """One end of a branch: its :class:`StopReason` and a message saying where and why."""

    reason: StopReason
    message: str

    def __str__(self) -> str:
        return self.message


@dataclass
class Point:
    """One solution on a branch.

    Attributes:
        u: the unknowns in the problem's own layout (enough to restart from this point).
        values: named scalars for output: continued parameters, states or orbit measures.
        stable: True/False, or None where stability is undefined.
        spectrum: eigenvalues (equilibria) or Floquet multipliers (cycles), complex.
        info: diagnostics (e.g. ``newton_iterations``, ``step``, ``error_estimate``).
        arclength: signed pseudo-arclength from the branch start.
    """

    u: np.ndarray
    values: dict[str, float]
    stable: bool | None = None
    spectrum: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    info: dict[str, Any] = field(default_factory=dict)
    arclength: float = 0.0


@dataclass
class SpecialPoint:
    """A labelled point: its type, the full parameter set, the state and type-specific data.

    ``data`` holds what applies: ``omega`` (HB), ``period``, ``max``/``min`` (per state name),
    ``eigenvalues`` or ``multipliers`` (complex arrays), ``stable``, ``located`` (True when refined
    by the point's defining system to solver tolerance), ``residual`` of that defining system.
    """

    type: str
    index: int
    params: dict[str, float]
    state: np.ndarray
    data: dict[str, Any] = field(default_factory=dict)
    u: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.type not in SPECIAL_TYPES:
            raise ValueError(f"unknown special point type {self.type!r}")


@dataclass
class Branch:
    """Points and special points of one continuation.

    Attributes:
        kind: ``"equilibrium"``, ``"periodic"``, or a two-parameter curve's type (``"HB"``, ``"LP"``...).
        parameters: names of the continued parameter(s).
        params: all parameter values at the start (the fixed ones stay so).
        state_names: the model's state names.
        points: the solutions in continuation order.
        special: the labelled special points (``index`` into ``points``).
        stops: why each end ended, in branch order (one :class:`Stop` for a branch traced one way, two
            for one traced both ways from its start).
        notes: diagnostics of the continuation (detections dropped on location, say).
    """

    kind: str
    parameters: list[str]
    params: dict[str, float]
    state_names: list[str]
    points: list[Point] = field(default_factory=list)
    special: list[SpecialPoint] = field(default_factory=list)
    stops: list[Stop] = field(default_factory=list)
    id: int = 0
    parent: tuple[int, int] | None = None  # (branch id, special point index) it was started from
    notes: list[str] = field(default_factory=list)  # diagnostics, e.g. detections dropped on location
    counters: dict[str, int] = field(
        default_factory=lambda: dict.fromkeys(
            ("corrector_calls", "rejected_steps", "refinements", "ipopt_fallbacks"), 0
        )
    )  # the engine's work: corrector calls, rejected steps, refinements, IPOPT fallbacks

    @property
    def stop_reason(self) -> str:
        """The ends' messages, ``; ``-joined (empty while the branch runs)."""
        return "; ".join(stop.message for stop in self.stops)

    @property
    def interrupted(self) -> bool:
        """Whether an end of the branch was cut by SIGINT or SIGTERM."""
        return any(stop.reason is StopReason.INTERRUPTED for stop in self.stops)

    def end(self, reason: StopReason, message: str) -> None:
        """Set the stop of the branch's (last) end: ``reason`` with ``message``."""
        stop = Stop(reason, message)
        if self.stops:
            self.stops[-1] = stop
        else:
            self.stops.append(stop)

    @property
    def n_points(self) -> int:
        return len(self.points)

    def column(self, name: str) -> np.ndarray:
        """The named value over all points (NaN where a point lacks it)."""
        return np.array([p.values.get(name, np.nan) for p in self.points], dtype=float)

    @property
    def stable(self) -> np.ndarray:
        """Stability per point: 1 stable, 0 unstable, -1 undefined."""
        return np.array([-1 if p.stable is None else int(p.stable) for p in self.points], dtype=int)

    def arrays(self) -> dict[str, np.ndarray]:
        """One array per value name over all points, plus ``stable``, ``arclength``, every scalar
        diagnostic of ``info`` (e.g. ``trivial_multiplier_error``, ``mesh_error``; NaN where a point
        lacks it) and ``spectrum`` (points x eigenvalues or multipliers, complex) when all have one."""
        names: dict[str, None] = {}
        diagnostics: dict[str, None] = {}
        for p in self.points:
            names.update(dict.fromkeys(p.values))
            diagnostics.update(dict.fromkeys(k for k, v in p.info.items() if _is_real_scalar(v)))
        out = {name: self.column(name) for name in names}
        out["stable"] = self.stable
        out["arclength"] = np.array([p.arclength for p in self.points])
        for key in diagnostics:
            out.setdefault(key, np.array([float(p.info.get(key, np.nan)) for p in self.points]))
        sizes = {np.size(p.spectrum) for p in self.points}
        if self.points and len(sizes) == 1 and sizes != {0}:
            out["spectrum"] = np.array([np.ravel(p.spectrum) for p in self.points], dtype=complex)
        return out

    def special_of(self, *types: str) -> list[SpecialPoint]:
        """Special points of the given types, in branch order."""
        return [s for s in self.special if s.type in types]


def join_opposite(backward: Branch, forward: Branch) -> Branch:
    """One branch from two halves traced from the same start in opposite directions.

    Points run from the end of ``backward`` through the shared start to the end of ``forward``;
    arclength increases along it. The start's labels are kept once (its EP only where it is an end).
    """
    nb = backward.n_points
    points = list(reversed(backward.points)) + forward.points[1:]
    s_back = [-p.arclength for p in reversed(backward.points)]
    for p, s in zip(points, s_back + [p.arclength for p in forward.points[1:]], strict=True):
        p.arclength = s
    special = [
        SpecialPoint(s.type, nb - 1 - s.index, s.params, s.state, s.data, s.u)
        for s in reversed(backward.special)
        if s.index != 0
    ] + [
        SpecialPoint(s.type, s.index + nb - 1, s.params, s.state, s.data, s.u)
        for s in forward.special
        if not (s.type == "EP" and s.index == 0)
    ]
    for end, at in ((backward, 0), (forward, len(points) - 1)):
        if not any(s.type == "EP" and s.index == at for s in special):
            first = max((s for s in end.special if s.type == "EP"), key=lambda s: s.index)  # its last
            special.insert(
                0 if at == 0 else len(special),
                SpecialPoint("EP", at, first.params, first.state, first.data, first.u),
            )
    return Branch(
        kind=forward.kind,
        parameters=forward.parameters,
        params=forward.params,
        state_names=forward.state_names,
        points=points,
        special=special,
        stops=backward.stops[-1:] + forward.stops[-1:],
        parent=forward.parent,
        notes=backward.notes + forward.notes,
        counters={k: backward.counters.get(k, 0) + forward.counters.get(k, 0) for k in forward.counters},
    )


def _is_real_scalar(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )
