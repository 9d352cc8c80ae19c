"""The unsafe region's outline: its slices joined along the two-parameter curves that bound it.

A slice's interval ends are located special values of its diagram (folds, tori, Hopf points), and
each lies on the two-parameter curve of that special point. Between two neighbouring slices, at
``y0`` and ``y1`` of the second parameter, the edge from an end ``(x0, y0)`` to the matching end
``(x1, y1)`` is (:func:`edge`):

    along one curve     both ends lie on it (it crosses ``y = y0`` within :data:`MATCH` of ``x0``,
                        ``y = y1`` within it of ``x1``, and no other curve passes much closer) and
                        its arc between them stays between the two slices: that arc;
    along two curves    one end on each, the curves meeting between the slices (within
                        :data:`MEET`, at a fold-torus point LPNS, a generalised Hopf point GH, ...):
                        the first's arc to the meeting point, the second's from it;
    straight            otherwise (the slices alone say nothing finer).

Distances are measured with the first parameter in units of the slices' extent in it and the
second in units of the slices' span. The region is one polygon per pair of overlapping intervals
of neighbouring slices (left edge up, right edge down), an interval overlapping none a band about
its slice; the outer boundary is one polyline through the slices' outer values, NaN-separated
where a slice has none.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.branch import Branch

MATCH = 1e-3  # an end lies on a curve crossing its slice this close (in the slices' extent)
MEET = 1e-2  # two curves meet where they pass this close (normalised coordinates)
BAND = 0.25  # a lone interval's band: this fraction of the distance to the nearest slice each way
MEETING_POINTS = ("LPNS", "GH", "CP", "BT", "ZH", "HH", "R1", "R2", "R3", "R4")  # snapped to when near


@dataclass
class Outline:
    """The region's polygons (each ``(n, 2)`` in (param, second)), its outer boundary as one
    polyline (``(n, 2)``, NaN rows between pieces) and, per edge of that boundary, how it was
    drawn: ``(y0, y1, how)`` with ``how`` "along C", "along A then B from (x, y)" or "straight"."""

    polygons: list[np.ndarray] = field(default_factory=list)
    outer: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    edges: list[tuple[float, float, str]] = field(default_factory=list)

    def record(self) -> dict[str, Any]:
        """Plain lists for JSON (NaN as None by the writer)."""
        return {
            "polygons": [p.tolist() for p in self.polygons],
            "outer": self.outer.tolist(),
            "edges": [list(e) for e in self.edges],
        }

    @classmethod
    def from_record(cls, record: Mapping[str, Any]) -> Outline:
        def rows(x: Any) -> np.ndarray:
            return np.array([[np.nan if v is None else v for v in r] for r in x], dtype=float).reshape(-1, 2)

        edges = [(float(a), float(b), str(how)) for a, b, how in record["edges"]]
        return cls([rows(p) for p in record["polygons"]], rows(record["outer"]), edges)


@dataclass
class Curve:
    """One two-parameter curve as a polyline ``xy`` (``(n, 2)``: param, second), its name and its
    codimension-two points (``(n, 2)``)."""

    name: str
    xy: np.ndarray
    special: np.ndarray

    @classmethod
    def of(cls, branch: Branch, name: str, param: str, second: str) -> Curve:
        xy = np.array([[p.values[param], p.values[second]] for p in branch.points], dtype=float)
        marks = [[sp.params[param], sp.params[second]] for sp in branch.special if sp.type in MEETING_POINTS]
        return cls(name, xy.reshape(-1, 2), np.array(marks, dtype=float).reshape(-1, 2))


@dataclass
class _Frame:
    """Normalised coordinates: ``(x - x0) / sx``, ``(y - y0) / sy``."""

    x0: float
    sx: float
    y0: float
    sy: float

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        return (np.asarray(xy, dtype=float) - [self.x0, self.y0]) / [self.sx, self.sy]


def outline(region: Any, curves: Mapping[str, Sequence[Branch]] | None = None) -> Outline:
    """The outline of ``region`` (an :class:`~.unsafe.UnsafeRegion`) along ``curves`` (name -> the
    branches of a curve analysis in (param, second)); without curves every edge is straight."""
    slices = sorted((s for s in region.slices if not s.error), key=lambda s: s.value)
    lines = [
        Curve.of(b, name if len(branches) == 1 else f"{name}[{k}]", region.param, region.second)
        for name, branches in (curves or {}).items()
        for k, b in enumerate(branches)
        if b.n_points > 1
    ]
    ends = [x for s in slices for i in s.intervals for x in i] + [s.outer for s in slices]
    ends = [x for x in ends if np.isfinite(x)]
    ys = [s.value for s in slices]
    if not ends:
        return Outline()
    sx = (max(ends) - min(ends)) or 1.0
    sy = (max(ys) - min(ys)) or 1.0
    frame = _Frame(min(ends), sx, min(ys), sy)
    outer, edges = _outer_boundary(slices, lines, frame)
    return Outline(_polygons(slices, lines, frame), outer, edges)


def _polygons(slices: Sequence[Any], lines: Sequence[Curve], frame: _Frame) -> list[np.ndarray]:
    """One polygon per pair of overlapping intervals of neighbouring slices (left edge up, right
    edge down), a band about its slice for an interval overlapping none."""
    ys = np.array([s.value for s in slices])
    gaps = np.abs(np.diff(ys))
    polygons = []
    for k, s in enumerate(slices):
        for lo, hi in s.intervals:
            partners = [
                (n, i)
                for n in (k - 1, k + 1)
                if 0 <= n < len(slices)
                for i in slices[n].intervals
                if i[0] <= hi and i[1] >= lo
            ]
            for n, (plo, phi) in partners:
                if n == k + 1:
                    left, _ = edge((lo, s.value), (plo, slices[n].value), lines, frame)
                    right, _ = edge((phi, slices[n].value), (hi, s.value), lines, frame)
                    polygons.append(np.vstack([left, right]))
            if not partners:
                half = BAND * gaps.min() if gaps.size else 0.01 * (1 + abs(s.value))
                y0, y1 = s.value - half, s.value + half
                polygons.append(np.array([[lo, y0], [hi, y0], [hi, y1], [lo, y1]]))
    return polygons


def _outer_boundary(
    slices: Sequence[Any], lines: Sequence[Curve], frame: _Frame
) -> tuple[np.ndarray, list[tuple[float, float, str]]]:
    """The polyline through the slices' outer values, each edge drawn by :func:`edge`, NaN rows
    where a slice has none; and how each edge was drawn."""
    rows: list[np.ndarray] = []
    edges: list[tuple[float, float, str]] = []
    for prev, s in zip([None, *slices], slices, strict=False):
        if not np.isfinite(s.outer):
            continue
        if prev is not None and np.isfinite(prev.outer):
            path, how = edge((prev.outer, prev.value), (s.outer, s.value), lines, frame)
            rows.append(path[1:])
            edges.append((prev.value, s.value, how))
            continue
        if rows:
            rows.append(np.full((1, 2), np.nan))
        rows.append(np.array([[s.outer, s.value]]))
    return (np.vstack(rows) if rows else np.zeros((0, 2))), edges


def edge(
    a: tuple[float, float], b: tuple[float, float], curves: Sequence[Curve], frame: _Frame
) -> tuple[np.ndarray, str]:
    """The edge from ``a`` to ``b`` (ends of intervals on two neighbouring slices) and how it was
    drawn: along one curve, along two meeting between the slices, or straight (module docstring)."""
    band = sorted((a[1], b[1]))
    at_a, at_b = _crossings(curves, a, frame), _crossings(curves, b, frame)
    best: tuple[float, np.ndarray, str] | None = None
    for ca, ta in at_a:
        for cb, tb in at_b:
            if ca is cb:
                arc = _arc(ca.xy, ta, tb)
                if _within(arc[:, 1], band, frame):
                    cost = _length(arc, frame)
                    if best is None or cost < best[0]:
                        best = (cost, arc, f"along {ca.name}")
                continue
            met = _meeting(ca, ta, cb, tb, band, frame)
            if met is not None:
                gap, ja, jb, point = met
                path = np.vstack([_arc(ca.xy, ta, ja), [point], _arc(cb.xy, jb, tb)])
                how = f"along {ca.name} then {cb.name} from ({point[0]:.7g}, {point[1]:.7g})"
                cost = _length(path, frame) + gap
                if best is None or cost < best[0]:
                    best = (cost, path, how)
    if best is None:
        return np.array([a, b], dtype=float), "straight"
    path = best[1]
    path[0], path[-1] = a, b  # the slices' own located values at the ends
    return path, best[2]


def _length(path: np.ndarray, frame: _Frame) -> float:
    return float(np.sum(np.hypot(*np.diff(frame(path), axis=0).T)))


def _crossings(curves: Sequence[Curve], end: tuple[float, float], frame: _Frame) -> list[tuple[Curve, float]]:
    """The curves crossing ``y = end[1]`` within :data:`MATCH` of ``end[0]``, each with its position
    ``t = i + s`` (segment ``i``, fraction ``s``); of several, those about as close as the closest
    (within ten times its distance): two curves pass through one end only at a meeting point."""
    found = []
    for c in curves:
        x, y = c.xy[:, 0], c.xy[:, 1]
        for i in range(len(y) - 1):
            lo, hi = sorted((y[i], y[i + 1]))
            if not lo <= end[1] <= hi:
                continue
            s = 0.0 if y[i + 1] == y[i] else (end[1] - y[i]) / (y[i + 1] - y[i])
            gap = abs(x[i] + s * (x[i + 1] - x[i]) - end[0])
            if gap <= MATCH * frame.sx:
                found.append((gap, c, i + s))
    closest = min((gap for gap, _, _ in found), default=0.0)
    return [(c, t) for gap, c, t in found if gap <= 10 * closest + 1e-9 * frame.sx]


def _point(xy: np.ndarray, t: float) -> np.ndarray:
    i = min(int(np.floor(t)), len(xy) - 2)
    return xy[i] + (t - i) * (xy[i + 1] - xy[i])


def _arc(xy: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """The polyline from position ``t0`` to ``t1`` (either way), its vertices between them included."""
    lo, hi = sorted((t0, t1))
    inner = xy[int(np.floor(lo)) + 1 : int(np.ceil(hi))]
    path = np.vstack([_point(xy, lo), inner, _point(xy, hi)])
    return path if t0 <= t1 else path[::-1]


def _within(y: np.ndarray, band: Sequence[float], frame: _Frame) -> bool:
    slack = MATCH * frame.sy
    return bool(np.all((y >= band[0] - slack) & (y <= band[1] + slack)))


def _stretch(curve: Curve, t: float, band: Sequence[float], frame: _Frame) -> tuple[int, int]:
    """The vertex range ``[i, j]`` of the curve about position ``t`` that stays between the slices."""
    slack, y = MATCH * frame.sy, curve.xy[:, 1]
    inside = (y >= band[0] - slack) & (y <= band[1] + slack)
    i, j = int(np.floor(t)), min(int(np.floor(t)) + 1, len(y) - 1)
    while i > 0 and inside[i - 1] and inside[i]:
        i -= 1
    while j < len(y) - 1 and inside[j + 1] and inside[j]:
        j += 1
    return i, j


def _meeting(
    ca: Curve, ta: float, cb: Curve, tb: float, band: Sequence[float], frame: _Frame
) -> tuple[float, float, float, np.ndarray] | None:
    """Where curves ``ca`` (from ``ta``) and ``cb`` (to ``tb``) pass closest between the slices, if
    within :data:`MEET`: ``(gap, position on ca, position on cb, the point)``; the point a labelled
    codimension-two point of either curve where one lies that close to it."""
    ia, ja = _stretch(ca, ta, band, frame)
    ib, jb = _stretch(cb, tb, band, frame)
    pa, pb = frame(ca.xy[ia : ja + 1]), frame(cb.xy[ib : jb + 1])
    if len(pa) < 2 or len(pb) < 2:
        return None
    best = None
    for k, p in enumerate(pa):  # each vertex of one against the segments of the other, both ways
        s, d = _nearest_on(pb, p)
        if best is None or d < best[0]:
            best = (d, ia + k, ib + s)
    for k, p in enumerate(pb):
        s, d = _nearest_on(pa, p)
        if d < best[0]:
            best = (d, ia + s, ib + k)
    gap, sa, sb = best
    if gap > MEET:
        return None
    point = 0.5 * (_point(ca.xy, min(sa, len(ca.xy) - 1)) + _point(cb.xy, min(sb, len(cb.xy) - 1)))
    marks = np.vstack([ca.special, cb.special])
    if len(marks):
        d = np.hypot(*(frame(marks) - frame(point)).T)
        if d.min() <= MEET:
            point = marks[int(np.argmin(d))]
    return gap, sa, sb, point


def _nearest_on(poly: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """The position ``t`` on polyline ``poly`` nearest to ``p`` and the distance."""
    a, b = poly[:-1], poly[1:]
    d = b - a
    length = np.einsum("ij,ij->i", d, d)
    s = np.clip(np.einsum("ij,ij->i", p - a, d) / np.where(length > 0, length, 1.0), 0.0, 1.0)
    dist = np.hypot(*(a + s[:, None] * d - p).T)
    k = int(np.argmin(dist))
    return k + float(s[k]), float(dist[k])
