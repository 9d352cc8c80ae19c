"""Curves in two parameters (of folds, Hopf points, folds of cycles, homoclinic orbits, ...): the part
every kind shares, the plane a curve is traced in (:class:`CurvePlane`) and the ranges of its two
parameters as the bounds of a branch traced both ways from a point along the second parameter.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .branch import Branch
from .continuation import Mark, Settings, continue_branch
from .problem import ContinuationProblem
from .scales import check_scale, to_internal
from .sparse import unit


@dataclass(frozen=True)
class CurvePlane:
    """The plane a two-parameter curve is traced in and where it is labelled.

    ``free = (q1, q2)`` are the parameters, ``ranges`` bound each (natural units, ``(lo, hi)``) and
    ``scales`` are those each is continued on; ``marks`` are values of ``q2`` labelled UZ. The
    sequences are kept as tuples; the ranges, scales and marks are checked where a curve is traced.
    """

    free: Sequence[str]
    ranges: Sequence[tuple[float, float]]
    scales: Sequence[str] = ("linear", "linear")
    marks: Sequence[float] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "free", tuple(self.free))
        object.__setattr__(self, "ranges", tuple(tuple(r) for r in self.ranges))
        object.__setattr__(self, "scales", tuple(self.scales))
        object.__setattr__(self, "marks", tuple(self.marks))


def continue_curve(
    problem: ContinuationProblem,
    u0: np.ndarray,
    indices: Sequence[int],
    plane: CurvePlane,
    settings: Settings | None = None,
    corrector: str = "auto",
    progress: str | None = None,
) -> Branch:
    """The curve of ``problem`` through ``u0`` in ``plane`` (its parameters the unknowns ``indices``),
    traced both ways, first along ``q2``, until it leaves the plane's ranges (natural units, continued
    on its scales), closes or the corrector fails.

    An empty range or a value a scale cannot take is an :class:`InputError`. ``settings`` default to
    steps of 1/200 (at most 1/50) of the widest range, with ``corrector``; the plane's marks are
    labelled UZ; ``progress`` is the label of the progress bar.
    """
    free, scales = plane.free, plane.scales
    bounds = {}
    for index, name, (lo, hi), scale in zip(indices, free, plane.ranges, scales, strict=True):
        if not hi > lo:
            raise InputError(f"empty range for {name}: [{lo:g}, {hi:g}]")
        check_scale(name, scale, lo, hi)
        bounds[index] = (to_internal(lo, scale), to_internal(hi, scale))
    span = max(hi - lo for lo, hi in bounds.values())
    settings = settings or Settings.for_span(span, 200, 50, corrector=corrector)
    check_scale(free[1], scales[1], *plane.marks)
    uz = [Mark(indices[1], to_internal(v, scales[1])) for v in plane.marks]
    direction = unit(problem.n_unknowns, indices[1])
    return continue_branch(problem, u0, direction, settings, bounds, uz, progress=progress, both_ways=True)
