"""Piecewise-smooth models: one smooth vector field per region of the state space, the regions
separated by switching surfaces ``h(y, p) = 0``.

A :class:`PiecewiseModel` is a set of :class:`Region` s, each an ordinary :class:`Model` (all with the
same states and parameters) valid where the surfaces' functions have the region's signs, and the
:class:`SwitchingSurface` s between them. A true freeplay of half-width ``d`` in the state ``alpha``
(:func:`deadband_model`) has two surfaces and three regions::

    h_upper = alpha - d,   h_lower = alpha + d
    below:   h_upper < 0,  h_lower < 0      M = K (alpha + d)
    inside:  h_upper < 0,  h_lower > 0      M = 0
    above:   h_upper > 0,  h_lower > 0      M = K (alpha - d)

The bilinear moment is continuous across both surfaces (only its slope jumps), so the vector field
is too: a Filippov-free, continuous piecewise-smooth system whose orbits cross the surfaces
transversally except at grazing.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import ModelError
from .ode import Model, named_index


@dataclass(frozen=True)
class SwitchingSurface:
    """The surface ``h(y, p) = y[state] - side * p[offset] = 0`` (``offset`` a parameter's name)."""

    name: str
    state: str
    offset: str
    side: int


@dataclass(frozen=True)
class Region:
    """Where every surface's ``h`` has the sign ``signs[surface]`` (+1 or -1); ``model`` is the
    smooth vector field that holds there."""

    name: str
    model: Model
    signs: Mapping[str, int]


@dataclass(frozen=True, eq=False)
class PiecewiseModel:
    """A piecewise-smooth autonomous ODE ``y' = f_r(y, p)`` in region ``r``.

    Attributes:
        name: model name.
        regions: the regions, each with its vector field and the signs of the surfaces in it.
        surfaces: the switching surfaces.
        description: one line.
    """

    name: str
    regions: Sequence[Region]
    surfaces: Sequence[SwitchingSurface]
    description: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "regions", tuple(self.regions))
        object.__setattr__(self, "surfaces", tuple(self.surfaces))
        first = self.regions[0].model
        for region in self.regions:
            if region.model.states != first.states or list(region.model.params) != list(first.params):
                raise ModelError(f"{self.name}: region {region.name!r} has other states or parameters")
            if set(region.signs) != {s.name for s in self.surfaces}:
                raise ModelError(f"{self.name}: region {region.name!r} does not sign every surface")
        if len({self._key(r.signs) for r in self.regions}) != len(self.regions):
            raise ModelError(f"{self.name}: two regions have the same signs")
        for surface in self.surfaces:
            self.state_index(surface.state)
            self.check_param(surface.offset)

    def _key(self, signs: Mapping[str, int]) -> tuple[int, ...]:
        return tuple(int(signs[s.name]) for s in self.surfaces)

    # --- the shared description ---------------------------------------------------------------
    @property
    def states(self) -> tuple[str, ...]:
        return self.regions[0].model.states

    @property
    def params(self) -> Mapping[str, float]:
        return self.regions[0].model.params

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def units(self) -> Mapping[str, str]:
        return self.regions[0].model.units

    def check_param(self, name: str) -> int:
        """Index of parameter ``name``; :class:`ModelError` naming the known ones if unknown."""
        return named_index(self.name, "parameter", list(self.params), name)

    def state_index(self, name: str) -> int:
        """Index of state ``name``; :class:`ModelError` if unknown."""
        return named_index(self.name, "state", self.states, name)

    def parameter_vector(self, overrides: Mapping[str, float] | None = None) -> np.ndarray:
        """The vector ``p`` in ``params`` order: datum values with ``overrides`` applied."""
        return self.regions[0].model.parameter_vector(overrides)

    def region(self, name: str) -> Region:
        """The region called ``name``; :class:`ModelError` if there is none."""
        for region in self.regions:
            if region.name == name:
                return region
        known = ", ".join(r.name for r in self.regions)
        raise ModelError(f"{self.name} has no region {name!r} (known: {known})")

    def surface(self, name: str) -> SwitchingSurface:
        """The switching surface called ``name``."""
        for surface in self.surfaces:
            if surface.name == name:
                return surface
        raise ModelError(f"{self.name} has no switching surface {name!r}")

    # --- surfaces -----------------------------------------------------------------------------
    @cached_property
    def surface_function(self) -> ca.Function:
        """``h(y, p)``: the column of every surface's function, in ``surfaces`` order."""
        y, p = self.regions[0].model.symbols
        model = self.regions[0].model
        h = [y[model.state_index(s.state)] - s.side * p[model.check_param(s.offset)] for s in self.surfaces]
        return ca.Function("h", [y, p], [ca.vertcat(*h)], ["y", "p"], ["h"])

    def surface_values(self, y: Sequence[float], p: Sequence[float]) -> np.ndarray:
        """``h(y, p)`` of every surface, numerically."""
        return np.asarray(self.surface_function(y, p)).ravel()

    def normal(self, surface: str) -> np.ndarray:
        """``dh/dy`` of ``surface`` (constant: the surfaces are planes ``y[state] = const``)."""
        n = np.zeros(self.n_states)
        n[self.states.index(self.surface(surface).state)] = 1.0
        return n

    def region_of(self, y: Sequence[float], p: Sequence[float]) -> str:
        """The region holding ``y`` (on a surface, ``h = 0`` counts as positive)."""
        signs = np.where(self.surface_values(y, p) >= 0, 1, -1)
        for region in self.regions:
            if self._key(region.signs) == tuple(signs):
                return region.name
        raise ModelError(f"{self.name}: no region has the signs {tuple(signs)}")

    def neighbour(self, region: str, surface: str) -> str | None:
        """The region across ``surface`` from ``region`` (None: ``surface`` does not bound it)."""
        signs = dict(self.region(region).signs)
        signs[surface] = -signs[surface]
        for other in self.regions:
            if self._key(other.signs) == self._key(signs):
                return other.name
        return None

    def boundaries(self, region: str) -> tuple[str, ...]:
        """The surfaces that bound ``region`` (crossing them leads to another region)."""
        return tuple(s.name for s in self.surfaces if self.neighbour(region, s.name) is not None)

    def vector_field(self, region: str, y: Sequence[float], p: Sequence[float]) -> np.ndarray:
        """``f_region(y, p)``, numerically."""
        return self.region(region).model(y, p)


DEADBAND_REGIONS = {-1: "below", 0: "inside", +1: "above"}  # the regions of a deadband by side


def deadband_model(
    name: str, build: Callable[[int], Model], state: str, half_width: str = "delta", description: str = ""
) -> PiecewiseModel:
    """The true freeplay of half-width ``p[half_width]`` in ``state``: regions ``below``, ``inside``,
    ``above`` with the fields ``build(-1)``, ``build(0)``, ``build(+1)`` (the pieces of
    :func:`~flutter_casadi.model.stiffness.bilinear_freeplay_piece`), surfaces ``upper``
    (``state = +d``) and ``lower`` (``state = -d``)."""
    surfaces = (
        SwitchingSurface("upper", state, half_width, +1),
        SwitchingSurface("lower", state, half_width, -1),
    )
    signs = {-1: {"upper": -1, "lower": -1}, 0: {"upper": -1, "lower": +1}, +1: {"upper": +1, "lower": +1}}
    regions = tuple(Region(DEADBAND_REGIONS[side], build(side), signs[side]) for side in (-1, 0, 1))
    return PiecewiseModel(name, regions, surfaces, description)
