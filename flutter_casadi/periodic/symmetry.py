"""The mirror image of a family of periodic orbits of a Z2-symmetric model.

Where ``f(-y, p) = -f(y, p)``, ``y(t) -> -y(t)`` maps every periodic orbit onto one with the same
period and parameters, and its Floquet multipliers onto the same multipliers (the monodromy matrix is
conjugated by ``-I``): the family through the mirror image of a Hopf point is the mirror image of the
family through the point itself, point by point and special point by special point. So is the half
of a family crossing a symmetric orbit at a symmetry-breaking branch point of cycles: with
``S y(t) = -y(t + T/2)``, the orbit there is ``S``-invariant and the crossing direction ``d`` has
``S d = -d`` (:func:`breaks_symmetry`), so the half along ``-d`` is the mirror image of the half along
``d``. Each is taken so instead of being computed again, each orbit checked on the collocation
residual: the image's residual must be minus the original's (to rounding), else :class:`MirrorError`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..core.branch import Branch, Point, SpecialPoint
from ..errors import ConvergenceError
from .collocation.mesh import Mesh
from .problem import PeriodicProblem

RESIDUAL_TOL = 1e-9  # relative to 1 + max |u|: |G(-u) + G(u)| on the collocation rows
SYMMETRIC_TOL = 1e-6  # relative: |S x - x| of a symmetric orbit, |S d + d| of a symmetry-breaking direction


class MirrorError(ConvergenceError):
    """The mirror image of an orbit is not an orbit (the model is not odd there)."""


def mirrored(u: np.ndarray) -> np.ndarray:
    """``u = [profile, T, lambda]`` with the profile negated."""
    image = np.array(u, float)
    image[:-2] *= -1.0
    return image


def breaks_symmetry(mesh: Mesh, x: np.ndarray, direction: np.ndarray, n_states: int) -> bool:
    """Whether the orbit ``x`` (``[profile, T, lambda]`` on ``mesh``) is its own half-period-shifted
    mirror image, ``S x = x`` with ``S y(tau) = -y(tau + 1/2)``, and ``direction`` is reversed by
    ``S`` (``S d = -d``, so its period and parameter components vanish), both to
    :data:`SYMMETRIC_TOL` of their size."""

    def shifted(v: np.ndarray) -> np.ndarray:
        profile = np.asarray(v[:-2], float).reshape(-1, n_states)
        return -mesh.evaluate(profile, mesh.nodes + 0.5).ravel()

    size_x, size_d = np.max(np.abs(x[:-2])), np.max(np.abs(direction))
    if size_x == 0 or size_d == 0:
        return False
    symmetric = np.max(np.abs(shifted(x) - x[:-2])) <= SYMMETRIC_TOL * size_x
    reversed_ = np.max(np.abs(shifted(direction) + direction[:-2])) <= SYMMETRIC_TOL * size_d
    return bool(symmetric and reversed_ and np.max(np.abs(direction[-2:])) <= SYMMETRIC_TOL * size_d)


def mirror_family(branch: Branch, problem: PeriodicProblem) -> Branch:
    """The family ``-y(t)`` of ``branch`` (computed with ``problem``): every point and special point
    mirrored (orbits and states negated, the ``max_``/``min_`` extrema exchanged and negated), stops
    and notes kept, the engine's counters zero. Each point is checked on ``problem``'s collocation
    residual on its own mesh (:data:`RESIDUAL_TOL`); :class:`MirrorError` where one fails."""
    names = branch.state_names
    image = Branch(branch.kind, list(branch.parameters), dict(branch.params), list(names))
    image.points = [_mirrored_point(p, names) for p in branch.points]
    image.special = [_mirrored_special(s, names) for s in branch.special]
    image.stops = list(branch.stops)
    image.notes = [*branch.notes, "the mirror image y -> -y of a family (Z2)"]
    for original, point in zip(branch.points, image.points, strict=True):
        _check(problem, original, point)
    return image


def _check(problem: PeriodicProblem, original: Point, point: Point) -> None:
    with problem.on_mesh(Mesh(original.info["mesh"], original.info["ncol"])):
        problem.reference = problem.layout.profile_of(original.u)  # its phase row is not compared
        a, b = problem.G(original.u)[:-1], problem.G(point.u)[:-1]
    misfit = float(np.max(np.abs(a + b)))
    if misfit > RESIDUAL_TOL * (1.0 + float(np.max(np.abs(original.u)))):
        name = problem.parameters[0]
        raise MirrorError(
            f"the mirror image of the orbit at {name} = {original.values[name]:.10g} is not an orbit "
            f"(residual {misfit:.3g})"
        )


def _extrema(values: dict, names: list[str]) -> dict:
    """``values`` with ``max_NAME``/``min_NAME`` exchanged and negated."""
    out = dict(values)
    for s in names:
        if f"max_{s}" in values:
            out[f"max_{s}"], out[f"min_{s}"] = -values[f"min_{s}"], -values[f"max_{s}"]
    return out


def _mirrored_point(point: Point, names: list[str]) -> Point:
    info = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in point.info.items()}
    return replace(point, u=mirrored(point.u), values=_extrema(point.values, names), info=info)


def _mirrored_special(sp: SpecialPoint, names: list[str]) -> SpecialPoint:
    data = dict(sp.data)
    if "max" in data and "min" in data:
        data["max"] = {s: -v for s, v in sp.data["min"].items()}
        data["min"] = {s: -v for s, v in sp.data["max"].items()}
    if "orbit" in data:  # (mesh, orbit) of a refined location
        data["orbit"] = (data["orbit"][0], mirrored(data["orbit"][1]))
    u = None if sp.u is None else mirrored(sp.u)
    return SpecialPoint(sp.type, sp.index, dict(sp.params), -np.asarray(sp.state, float), data, u)
