"""Equilibria of piecewise-affine models in closed form, and boundary-equilibrium bifurcations.

In each region of a :class:`~flutter_casadi.model.piecewise.PiecewiseModel` whose fields are affine,
``f_r(y) = A_r y + b_r`` (``A_r = f_y(0)``, ``b_r = f(0)``), the region's equilibrium is the solution
of ``A_r y = -b_r``. It is *admissible* where it lies in its region (every surface's ``h`` with the
region's sign), *virtual* otherwise; its linear stability is that of ``A_r``. A boundary equilibrium
is a parameter value where a region's equilibrium lies on one of the surfaces bounding that region,
``h_s(y_r(lambda)) = 0``: there an admissible equilibrium meets a corner of the deadband and turns
virtual (a boundary-equilibrium bifurcation: persistence or a non-smooth fold, by the regions'
eigenvalues on both sides).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..model.ode import Model
from ..model.piecewise import PiecewiseModel

AFFINE_TOLERANCE = 1e-9  # relative misfit of f(y) = A y + b at a test point above which a field is not affine


@dataclass
class RegionEquilibrium:
    """The equilibrium ``state`` of region ``region``'s affine field, its ``eigenvalues`` and whether
    it lies in its region (``admissible``)."""

    region: str
    state: np.ndarray
    eigenvalues: np.ndarray
    admissible: bool

    @property
    def stable(self) -> bool:
        """All eigenvalues in the open left half-plane."""
        return bool(np.all(self.eigenvalues.real < 0))


@dataclass
class BoundaryEquilibrium:
    """Where region ``region``'s equilibrium ``state`` lies on ``surface`` at ``param = value``."""

    param: str
    value: float
    region: str
    surface: str
    state: np.ndarray


def affine_form(model: Model, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(A, b)`` with ``f(y, p) = A y + b`` exactly; :class:`ModelError` if the field is not affine
    (checked at one test point)."""
    zero = np.zeros(model.n_states)
    A, b = np.asarray(model.jacobian(zero, p)[0]), model(zero, p)
    y = np.linspace(1.0, 2.0, model.n_states) * 1e-2
    f = model(y, p)
    if np.linalg.norm(f - (A @ y + b)) > AFFINE_TOLERANCE * (np.linalg.norm(f) + np.linalg.norm(b) + 1e-300):
        raise ModelError(f"model {model.name!r} is not affine in its states: no closed-form equilibrium")
    return A, b


def region_equilibria(
    pmodel: PiecewiseModel, params: Mapping[str, float] | None = None
) -> list[RegionEquilibrium]:
    """Every region's equilibrium ``y = -A_r^-1 b_r`` (admissible or virtual) at ``params`` (over the
    datum); a region whose ``A_r`` is singular has none (skipped)."""
    p = pmodel.parameter_vector(params)
    out = []
    for region in pmodel.regions:
        A, b = affine_form(region.model, p)
        try:
            y = np.linalg.solve(A, -b)
        except np.linalg.LinAlgError:
            continue
        h = pmodel.surface_values(y, p)
        admissible = all(h[k] * region.signs[s.name] >= 0 for k, s in enumerate(pmodel.surfaces))
        out.append(RegionEquilibrium(region.name, y, np.linalg.eigvals(A), admissible))
    return out


def piecewise_equilibria(
    pmodel: PiecewiseModel, params: Mapping[str, float] | None = None
) -> list[RegionEquilibrium]:
    """The admissible equilibria of ``pmodel`` at ``params``: the physical ones."""
    return [e for e in region_equilibria(pmodel, params) if e.admissible]


def boundary_equilibria(
    pmodel: PiecewiseModel,
    param: str,
    span: tuple[float, float],
    params: Mapping[str, float] | None = None,
    samples: int = 200,
) -> list[BoundaryEquilibrium]:
    """The values of ``param`` in ``span`` where a region's equilibrium crosses a surface bounding
    that region: sign changes of ``h_s(y_r(param))`` on ``samples`` uniform values, each located by
    Brent's method to rounding (a pole of ``y_r``, where ``A_r`` turns singular, is not a crossing)."""
    base = dict(params or {})
    pmodel.regions[0].model.check_param(param)

    def distance(region: str, k: int, value: float) -> float:
        p = pmodel.parameter_vector({**base, param: value})
        A, b = affine_form(pmodel.region(region).model, p)
        return float(pmodel.surface_values(np.linalg.solve(A, -b), p)[k])

    from scipy import optimize  # here: scipy.optimize costs the command line 0.4 s to import

    grid = np.linspace(span[0], span[1], samples)
    found = []
    for region in pmodel.regions:
        for k, surface in enumerate(pmodel.surfaces):
            if surface.name not in pmodel.boundaries(region.name):
                continue
            values = np.array([distance(region.name, k, v) for v in grid])
            for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True):
                if not (np.isfinite(fa) and np.isfinite(fb)) or fa * fb > 0:
                    continue
                value = optimize.brentq(
                    lambda v, r=region.name, k=k: distance(r, k, v), a, b, xtol=1e-15, rtol=1e-15
                )
                if abs(distance(region.name, k, value)) > 1e-6 * (abs(fa) + abs(fb)):
                    continue  # a pole: y_r jumps through infinity, not through the surface
                p = pmodel.parameter_vector({**base, param: value})
                A, b_ = affine_form(region.model, p)
                found.append(
                    BoundaryEquilibrium(
                        param, float(value), region.name, surface.name, np.linalg.solve(A, -b_)
                    )
                )
    return sorted(found, key=lambda e: e.value)
