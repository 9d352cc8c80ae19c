"""Curves in two parameters (of folds, Hopf points, folds of cycles, homoclinic orbits, ...): the part
every kind shares, the ranges of the two parameters as the bounds of a branch traced both ways from a
point along the second parameter.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from .branch import Branch
from .continuation import Mark, Settings, continue_branch
from .problem import ContinuationProblem
from .scales import check_scale, to_internal
from .sparse import unit


def continue_curve(
    problem: ContinuationProblem,
    u0: np.ndarray,
    indices: Sequence[int],
    free: Sequence[str],
    ranges: Sequence[tuple[float, float]],
    scales: Sequence[str],
    settings: Settings | None = None,
    corrector: str = "auto",
    marks: Sequence[float] = (),
    progress: str | None = None,
) -> Branch:
    """The curve of ``problem`` through ``u0`` in the parameters ``free`` (unknowns ``indices``),
    traced both ways, first along ``free[1]``, until it leaves ``ranges`` (natural units, continued on
    ``scales``), closes or the corrector fails.

    An empty range or a value a scale cannot take is an :class:`InputError`. ``settings`` default to
    steps of 1/200 (at most 1/50) of the widest range, with ``corrector``; ``marks`` are values of
    ``free[1]`` labelled UZ; ``progress`` is the label of the progress bar.
    """
    bounds = {}
    for index, name, (lo, hi), scale in zip(indices, free, ranges, scales, strict=True):
        if not hi > lo:
            raise InputError(f"empty range for {name}: [{lo:g}, {hi:g}]")
        check_scale(name, scale, lo, hi)
        bounds[index] = (to_internal(lo, scale), to_internal(hi, scale))
    span = max(hi - lo for lo, hi in bounds.values())
    settings = settings or Settings.for_span(span, 200, 50, corrector=corrector)
    check_scale(free[1], scales[1], *marks)
    uz = [Mark(indices[1], to_internal(v, scales[1])) for v in marks]
    direction = unit(problem.n_unknowns, indices[1])
    return continue_branch(problem, u0, direction, settings, bounds, uz, progress=progress, both_ways=True)
