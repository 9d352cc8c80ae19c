"""The unsafe region: where the equilibrium is linearly stable but a stable cycle coexists with it.

Computed from one-parameter diagrams, one per value of a second parameter (K_psi for the basic
model): the equilibrium branches with their Hopf points and the cycle families with their folds,
period doublings, tori and homoclinic ends, each point with its stability. On each diagram
(:func:`region_slice`):

    stable equilibria  E = the param-extents of the runs of stable equilibrium points;
    stable cycles      C = the param-extents of the runs of stable cycles;
    unsafe             U = E & C (a stable LCO coexists with a stable equilibrium);
    safe               S = E - C.

A run's extent reaches the special points that bound it (LPC, PD, NS, HB, ...): the engine inserts
them, located by their defining systems, as points of the branch, so an interval ends at a located
fold or Hopf value, not at a step. The outer (nonlinear) boundary is the inner end of the safe
interval that reaches the end of the diagram's range where the equilibrium is stable (the top for
the flutter models): beyond it every state settles on the equilibrium; the linear boundary is the
inner end of the stable-equilibrium interval reaching that end. Where no stable interval reaches
either end (a stable window between two Hopf points, as on the gimballed model's main branches), the
upper end of the last stable interval stands for the range's. The region of a
slice is the list of intervals of U, each with the largest amplitude of the stable cycles in it.

:func:`unsafe_region` computes the diagrams over the values (a bar on a terminal, a signal keeping
the slices done) and returns an :class:`UnsafeRegion`, saved as arrays (:meth:`UnsafeRegion.arrays`)
and as JSON (:meth:`UnsafeRegion.record`); :mod:`.unsafe_outline` joins its slices along the
two-parameter curves of the special points that bound them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core import interrupt
from ..core.branch import Branch, StopReason
from ..errors import FlutterError, one_line
from .unsafe_outline import Outline, outline

Intervals = list[tuple[float, float]]
ENDS_TOL = 1e-3  # of a run's extent: its points beyond a located end are the branch's coarser mesh
BOUNDING = ("LPC", "PD", "NS", "BPC", "HOM", "HB", "LP", "BP")  # special points where stability changes
TOUCH = 1e-9  # relative: intervals closer than this are one


@dataclass
class Run:
    """A maximal run of stable points on one branch: its extent in the parameter, the largest
    amplitude (``max |state|`` over the cycles; 0 for equilibria) and the amplitude at each point;
    ``bound``: the parameter at the run's end where its branch stopped on the range's bound (the
    family goes on past it), else None."""

    lo: float
    hi: float
    amplitude: float
    values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    amplitudes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    bound: float | None = None

    def reaching(self, ends: Sequence[float]) -> tuple[float, float]:
        """The run's extent, out to the nearest of the range's ``ends`` if it stopped on a bound (its
        last point lies within a step of the bound, not on it)."""
        if self.bound is None or not ends:
            return self.lo, self.hi
        end = min(ends, key=lambda e: abs(e - self.bound))
        return min(self.lo, end), max(self.hi, end)


@dataclass
class Slice:
    """The region on one diagram, at ``value`` of the second parameter.

    ``intervals``: the unsafe intervals of the first parameter, ``amplitudes`` the largest stable
    amplitude in each; ``cycles`` and ``equilibria`` the intervals of stable cycles and stable
    equilibria; ``outer`` and ``linear`` the nonlinear and linear boundaries (NaN where the diagram
    has none); ``hopf``, ``folds``, ``homoclinic``: the HB values on the equilibria, the LPC and HOM
    values on the cycles, ``homoclinic_error`` each HOM value's drift over the last doubling of its
    period (NaN if unknown: the estimate of its error, the families' HOM test); ``end``: the end of
    the diagram's range on the stable equilibria's side (the top for the flutter models: stiffer is
    safer); ``error``: why the diagram failed, if it did.
    """

    value: float
    intervals: Intervals = field(default_factory=list)
    amplitudes: list[float] = field(default_factory=list)
    cycles: Intervals = field(default_factory=list)
    equilibria: Intervals = field(default_factory=list)
    outer: float = math.nan
    linear: float = math.nan
    hopf: list[float] = field(default_factory=list)
    folds: list[float] = field(default_factory=list)
    homoclinic: list[float] = field(default_factory=list)
    homoclinic_error: list[float] = field(default_factory=list)
    end: float = math.nan
    error: str = ""

    def contains(self, x: float) -> bool:
        """Whether ``x`` of the first parameter lies in an unsafe interval."""
        return any(lo <= x <= hi for lo, hi in self.intervals)


@dataclass
class UnsafeRegion:
    """The unsafe region of a model in ``(param, second)``: one :class:`Slice` per value of
    ``second``, amplitudes those of the state ``amplitude``; ``interrupted`` if a signal stopped it;
    ``outline`` its polygons and outer boundary (:func:`~.unsafe_outline.outline`; the slices
    joined straight unless drawn along curves); ``curves`` the two-parameter curves it traced
    (:func:`~.analyses.run_unsafe` with ``trace``), saved as branches of their own."""

    param: str
    second: str
    amplitude: str
    slices: list[Slice]
    interrupted: bool = False
    outline: Outline | None = None
    curves: list[Branch] = field(default_factory=list)

    def draw_outline(self, curves: Mapping[str, Sequence[Branch]]) -> None:
        """Set :attr:`outline` along ``curves`` (name -> the branches of a curve analysis) and along
        the region's own traced :attr:`curves`."""
        own = {f"{c.kind} curve {c.id}": [c] for c in self.curves}
        self.outline = outline(self, {**curves, **own})

    @property
    def values(self) -> np.ndarray:
        return np.array([s.value for s in self.slices])

    def arrays(self) -> dict[str, np.ndarray]:
        """Flat arrays for an NPZ: per slice ``values``, ``outer``, ``linear``; per interval
        ``interval_lo``, ``interval_hi``, ``interval_amplitude`` and the slice it is in, ``interval_slice``;
        the same for the special values (``folds``, ``hopf``, ``homoclinic``, ``homoclinic_error``
        with ``*_slice``)."""
        out: dict[str, np.ndarray] = {
            "values": self.values,
            self.second: self.values,
            "outer": np.array([s.outer for s in self.slices]),
            "linear": np.array([s.linear for s in self.slices]),
            "end": np.array([s.end for s in self.slices]),
        }
        rows = [
            (k, lo, hi, a)
            for k, s in enumerate(self.slices)
            for (lo, hi), a in zip(s.intervals, s.amplitudes, strict=True)
        ]
        table = np.array(rows, dtype=float).reshape(-1, 4)
        out |= {"interval_slice": table[:, 0].astype(int), "interval_lo": table[:, 1],
                "interval_hi": table[:, 2], "interval_amplitude": table[:, 3]}  # fmt: skip
        for name in ("folds", "hopf", "homoclinic", "homoclinic_error"):
            found = [(k, x) for k, s in enumerate(self.slices) for x in getattr(s, name)]
            pairs = np.array([(k, math.nan if x is None else x) for k, x in found], float).reshape(-1, 2)
            out |= {name: pairs[:, 1], f"{name}_slice": pairs[:, 0].astype(int)}
        if self.outline is not None:
            shapes = self.outline.polygons or [np.zeros((0, 2))]
            out |= {"outer_boundary": self.outline.outer, "polygon_xy": np.vstack(shapes),
                    "polygon_index": np.repeat(np.arange(len(shapes)), [len(p) for p in shapes])}  # fmt: skip
        return out

    @classmethod
    def from_record(cls, record: dict[str, Any]) -> UnsafeRegion:
        """The region back from :meth:`record` as JSON wrote it (None for NaN)."""
        nan = {"outer", "linear", "end"}
        slices = [
            Slice(**{k: (math.nan if k in nan and v is None else v) for k, v in s.items()})
            for s in record["slices"]
        ]
        for s in slices:
            s.intervals = [tuple(i) for i in s.intervals]
        head = (record["param"], record["second"], record["amplitude"])
        region = cls(*head, slices, bool(record.get("interrupted")))
        drawn = record.get("outline")
        region.outline = Outline.from_record(drawn) if drawn else outline(region)
        return region

    def record(self) -> dict[str, Any]:
        """The region as plain JSON-able data (NaN kept as None by :func:`~.io.jsonable`)."""
        head = {"param": self.param, "second": self.second, "amplitude": self.amplitude}
        drawn = {"outline": self.outline.record()} if self.outline is not None else {}
        return {**head, "interrupted": self.interrupted, "slices": [vars(s) for s in self.slices], **drawn}


# ---- intervals ----------------------------------------------------------------------------------


def union(intervals: Sequence[tuple[float, float]]) -> Intervals:
    """The union of closed intervals as sorted disjoint intervals."""
    out: Intervals = []
    for lo, hi in sorted(intervals):
        if out and lo <= out[-1][1] + TOUCH * (1 + abs(lo)):
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def intersection(a: Intervals, b: Intervals) -> Intervals:
    """The intersection of two unions of intervals (empty and single-point pieces dropped)."""
    pieces = [(max(p[0], q[0]), min(p[1], q[1])) for p in union(a) for q in union(b)]
    return union([(lo, hi) for lo, hi in pieces if hi > lo])


def difference(a: Intervals, b: Intervals) -> Intervals:
    """``a`` without ``b`` (both unions of intervals)."""
    out = union(a)
    for qlo, qhi in union(b):
        out = [
            piece
            for lo, hi in out
            for piece in ((lo, min(hi, qlo)), (max(lo, qhi), hi))
            if piece[1] > piece[0]
        ]
    return union(out)


# ---- one diagram --------------------------------------------------------------------------------


def stable_runs(branch: Branch, param: str, amplitude: str | None = None) -> list[Run]:
    """The runs of stable points of ``branch`` in ``param``, each reaching the special points that
    bound it (a located fold or Hopf point is a point of the branch, its stability undecided), and
    ending at such a point's located value where the run's points pass it by less than
    :data:`ENDS_TOL` of the run (the branch's own mesh puts a fold a little farther out); with
    ``amplitude`` (a state name) on a family of cycles, ``max |state|`` over each cycle."""
    located = {sp.index: float(sp.params[param]) for sp in branch.special if sp.type in BOUNDING}
    bounding = set(located)
    x = np.array([p.values[param] for p in branch.points])
    for k, value in located.items():  # located again on a refined mesh: its value, not the point's
        x[k] = value
    stable = np.array([p.stable is True and k not in bounding for k, p in enumerate(branch.points)])
    size = np.zeros(len(x))
    if amplitude is not None and branch.kind == "periodic":
        size = np.array(
            [max(p.values[f"max_{amplitude}"], -p.values[f"min_{amplitude}"]) for p in branch.points]
        )
    ends = [0, len(x) - 1][2 - len(branch.stops) :] if branch.stops else []  # the ends' stops in order
    on_bound = {k for k, stop in zip(ends, branch.stops, strict=True) if stop.reason is StopReason.RANGE_END}
    runs: list[Run] = []
    k = 0
    while k < len(x):
        if not stable[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(x) and stable[j + 1]:
            j += 1
        lo = k - 1 if k - 1 in bounding else k
        hi = j + 1 if j + 1 in bounding else j
        xs, sizes = x[lo : hi + 1], size[lo : hi + 1]
        first, last = float(xs.min()), float(xs.max())
        for end in (x[i] for i in {lo, hi} & bounding):  # a run turning at a fold ends there
            if 0 < last - end < ENDS_TOL * (last - first):
                last = end
            if 0 < end - first < ENDS_TOL * (last - first):
                first = end
        bound = next((float(x[i]) for i in (lo, hi) if i in on_bound), None)
        runs.append(Run(first, last, float(sizes.max()), xs, sizes, bound))
        k = j + 1
    return runs


def region_slice(branches: Sequence[Branch], param: str, value: float, amplitude: str) -> Slice:
    """The unsafe intervals of one diagram (equilibrium branches and cycle families in ``param``)."""
    equilibria = [b for b in branches if b.kind == "equilibrium"]
    cycles = [b for b in branches if b.kind == "periodic"]
    eq_runs = [r for b in equilibria for r in stable_runs(b, param)]
    cycle_runs = [r for b in cycles for r in stable_runs(b, param, amplitude)]
    xs = [p.values[param] for b in equilibria for p in b.points]
    ends = [max(xs), min(xs)] if xs else []
    E, C = union([(r.lo, r.hi) for r in eq_runs]), union([r.reaching(ends) for r in cycle_runs])
    unsafe = intersection(E, C)
    end = next((x for x in ends if any(_touches(i, x) for i in E)), math.nan)  # the stable side's end
    if math.isnan(end) and E:  # no stable run reaches the range: a window between two Hopf points
        end = E[-1][1]
    safe = [i for i in difference(E, C) if _touches(i, end)]
    stable = [i for i in E if _touches(i, end)]

    def special(kinds: Sequence[Branch], kind: str) -> list[float]:
        return sorted(float(sp.params[param]) for b in kinds for sp in b.special if sp.type == kind)

    homs = sorted(
        (float(sp.params[param]), float(sp.data.get("error", math.nan)))
        for b in cycles for sp in b.special if sp.type == "HOM"
    )  # fmt: skip

    return Slice(
        value,
        unsafe,
        [_largest(cycle_runs, lo, hi) for lo, hi in unsafe],
        C,
        E,
        outer=_inner(safe[0], end) if safe else math.nan,
        linear=_inner(stable[0], end) if stable else math.nan,
        hopf=special(equilibria, "HB"),
        folds=special(cycles, "LPC"),
        homoclinic=[value for value, _ in homs],
        homoclinic_error=[error for _, error in homs],
        end=float(end),
    )


def _touches(interval: tuple[float, float], x: float) -> bool:
    return any(abs(e - x) <= TOUCH * (1 + abs(x)) for e in interval)


def _inner(interval: tuple[float, float], end: float) -> float:
    """The end of ``interval`` away from the range's end ``end``."""
    return interval[0] if abs(interval[1] - end) <= abs(interval[0] - end) else interval[1]


def _largest(runs: Sequence[Run], lo: float, hi: float) -> float:
    """The largest amplitude of the stable cycles with their parameter in ``[lo, hi]``, the runs'
    amplitudes interpolated at the ends (:func:`_at`)."""
    best = 0.0
    for r in runs:
        if r.hi < lo or r.lo > hi:
            continue
        inside = r.amplitudes[(r.values >= lo) & (r.values <= hi)]
        best = max(best, float(inside.max()) if inside.size else 0.0, *_at(r, lo), *_at(r, hi))
    return best


def _at(run: Run, x: float) -> list[float]:
    """The run's amplitudes where its parameter crosses ``x``: quadratic through the segment's ends
    and the neighbour on the far side where the parameter is monotone there, else linear."""
    out = []
    v, a = run.values, run.amplitudes
    for k in range(len(v) - 1):
        if v[k] == v[k + 1] or not min(v[k], v[k + 1]) <= x <= max(v[k], v[k + 1]):
            continue
        near = [k - 1, k, k + 1] if k + 2 >= len(v) else [k, k + 1, k + 2]
        dv = np.diff(v[near])
        if len(near) == 3 and (np.all(dv > 0) or np.all(dv < 0)):
            out.append(float(np.polyval(np.polyfit(v[near], a[near], 2), x)))
        else:
            out.append(float(a[k] + (a[k + 1] - a[k]) * (x - v[k]) / (v[k + 1] - v[k])))
    return out


# ---- over the second parameter ------------------------------------------------------------------


def unsafe_region(
    diagram: Callable[[float], Sequence[Branch]],
    values: Sequence[float],
    param: str,
    second: str,
    amplitude: str,
    progress: bool = False,
) -> UnsafeRegion:
    """The unsafe region from ``diagram(value)`` (the one-parameter diagram in ``param`` at each value
    of ``second``) over ``values``. A diagram that fails gives a slice with its one-line ``error``;
    a signal stops the loop with the slices done (the region ``interrupted``)."""
    region = UnsafeRegion(param, second, amplitude, [])
    bar = _bar(len(values), second, progress)
    try:
        with interrupt.partial():
            for value in values:
                if bar is not None:
                    bar.set_postfix_str(f"{second}={value:.6g}", refresh=True)
                try:
                    branches = diagram(float(value))
                except FlutterError as exc:
                    region.slices.append(Slice(float(value), error=one_line(exc)))
                else:
                    if interrupt.stopping(branches):
                        region.interrupted = True
                        break
                    region.slices.append(region_slice(branches, param, float(value), amplitude))
                if bar is not None:
                    bar.update()
    finally:
        if bar is not None:
            bar.close()
    region.interrupted = region.interrupted or interrupt.stopping()
    region.outline = outline(region)
    return region


def _bar(total: int, second: str, show: bool):
    """A bar of the diagrams (on a terminal: the command line decides)."""
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(
        total=total, desc=f"unsafe region over {second}", unit="diagram", leave=False, dynamic_ncols=True
    )
