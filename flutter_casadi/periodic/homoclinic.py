"""Homoclinic orbits approximated by long-period orbits: continuation at a fixed large period.

A family approaching a homoclinic orbit ends at HOM where its period blows up
(:func:`~flutter_casadi.periodic.families.continue_orbits`). The HOM orbit, a periodic orbit of
large period ``T``, is then followed in two parameters with ``T`` held fixed: the standard
approximation of the homoclinic curve in the plane of the two parameters (AUTO's fixed-period
continuation, as in its demos ahead of HomCont; the error in the parameters is of order
``exp(-lambda T)`` with ``lambda`` the weakest eigenvalue of the saddle, so it shrinks fast as
``T`` grows). :class:`FixedPeriodProblem` is the collocation problem of
:class:`~flutter_casadi.periodic.problem.PeriodicProblem` with the period a datum and the second
parameter in the period's slot of the unknowns, so that meshes, remeshing, Floquet multipliers and
the engine are the same.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cached_property

import casadi as ca
import numpy as np

from ..core.branch import Branch, Point, SpecialPoint
from ..core.continuation import Settings
from ..core.curves import CurvePlane, continue_curve
from ..core.problem import Event
from ..errors import InputError
from ..model.ode import Model
from .collocation.mesh import Mesh
from .problem import PeriodicProblem


class FixedPeriodProblem(PeriodicProblem):
    """Orbits of a fixed period in the two parameters ``free = (param, second)``.

    ``u = [profile, second, param]`` (the second parameter sits where
    :class:`PeriodicProblem` keeps ``T``); ``u_orbit`` is a first orbit in the periodic layout
    ``[profile, T, param]`` on ``mesh``, whose ``T`` becomes the fixed period; the other parameters
    (and ``second``'s first value) are ``params``.
    """

    kind = "periodic"
    test_names = ()  # cycle bifurcations are located on the one-parameter families
    uses_determinant = False

    def __init__(
        self,
        model: Model,
        free: Sequence[str],
        params: Mapping[str, float] | None,
        mesh: Mesh,
        u_orbit: np.ndarray,
        adapt_every: int = 3,
    ):
        param, second = free
        super().__init__(model, param, params, mesh, u_orbit, adapt_every)
        lay = self.layout
        self.second = second
        self.second_slot = model.check_param(second)
        self.period_value = float(u_orbit[lay.period])
        self.parameters = [param, second]
        self.max_period = None
        u = np.array(u_orbit, float)
        u[lay.period] = self.params[second]
        self.start = u
        for derived in ("residual", "jacobian", "evaluators"):  # the periodic problem's, if built
            self.__dict__.pop(derived, None)

    # symbolic (IPOPT, second derivatives): the collocation system's residual with T a datum, built on
    # first use for the current mesh size (dropped with it, as the periodic problem's are)
    @cached_property
    def residual(self) -> ca.Function:
        lay = self.layout
        um, dm = ca.MX.sym("u", lay.size), ca.MX.sym("data", lay.data_size + 1)
        return ca.Function("fixed_period", [um, dm], [self.system.residual(*self._mapped(um, dm))])

    @cached_property
    def jacobian(self) -> ca.Function:
        um, dm = ca.MX.sym("u", self.layout.size), ca.MX.sym("data", self.layout.data_size + 1)
        return ca.Function("G_u", [um, dm], [ca.jacobian(self.residual(um, dm), um)])

    @cached_property
    def evaluators(self):
        """``G`` and ``G_u`` from the collocation system's numeric kernels: the periodic ones at the
        mapped ``(u, data)``, the period's column replaced by the second parameter's."""
        numeric = self.system.numeric
        return (
            lambda u, data: numeric.residual(*self._mapped(u, data)),
            lambda u, data: (self._with_second_column(numeric.jacobian(*self._mapped(u, data))[0], u, data),),
        )

    def bordered_jacobian(self, u: np.ndarray, row: np.ndarray):
        """``[G_u; row^T]`` on the collocation system's bordered pattern (condensed by intervals)."""
        uu, dd = self._mapped(u, self.data())
        return self._with_second_column(self.system.numeric.bordered_jacobian(uu, dd, row), u, self.data())

    def _with_second_column(self, J, u: np.ndarray, data: np.ndarray):
        """``J`` (the periodic Jacobian, plain or bordered) with its ``T`` column's collocation entries
        (the first ``N n m`` of the column, in row order) replaced by ``dG/d second``, in place."""
        P, rows = self.layout.period, self.layout.ntst * self.layout.n_states * self.layout.ncol
        start = J.indptr[P]
        J.data[start : start + rows] = self.system.numeric.parameter_column(
            *self._mapped(u, data), self.second_slot
        )
        return J

    def _mapped(self, u, data):
        """The periodic problem's ``(u, data)``: ``T`` from the data, ``second`` into the parameters."""
        lay = self.layout
        k = lay.params_block.start + self.second_slot
        if isinstance(u, np.ndarray):
            uu, dd = u.copy(), np.array(data[:-1], float)
            uu[lay.period], dd[k] = data[-1], u[lay.period]
            return uu, dd
        uu = ca.vertcat(u[: lay.period], data[-1], u[lay.parameter])
        dd = ca.vertcat(data[:k], u[lay.period], data[k + 1 : lay.data_size])
        return uu, dd

    @property
    def parameter_indices(self) -> tuple[int, ...]:
        return (self.layout.parameter, self.layout.period)

    def unknown_name(self, index: int) -> str:
        return self.second if index == self.layout.period else super().unknown_name(index)

    def data(self) -> np.ndarray:
        return np.append(super().data(), self.period_value)

    def multipliers(self, u: np.ndarray) -> np.ndarray:
        from .collocation.floquet import floquet_multipliers

        uu, dd = self._mapped(u, self.data())
        return floquet_multipliers(self.system.jacobian_blocks(uu, dd), self.layout.n_states)

    def orbit_data(self, u: np.ndarray) -> dict:
        d = super().orbit_data(u)
        d["period"] = self.period_value
        return d

    def point(self, u: np.ndarray) -> Point:
        p = super().point(u)
        p.values["period"] = self.period_value
        p.values[self.second] = float(u[self.layout.period])
        return p

    def special_point(self, event: Event, index: int) -> SpecialPoint:
        sp = super().special_point(event, index)
        sp.params[self.second] = float(event.u[self.layout.period])
        return sp

    @classmethod
    def from_orbit_point(cls, problem: PeriodicProblem, point: Point, second: str) -> FixedPeriodProblem:
        """The fixed-period problem through a computed orbit ``point`` of ``problem`` (its HOM point, say)."""
        mesh = Mesh(point.info["mesh"], point.info["ncol"])
        param = problem.parameters[0]
        params = {**problem.params, param: float(point.u[problem.parameter_index])}
        return cls(problem.model, (param, second), params, mesh, point.u, problem.adapt_every)


def homoclinic_curve(
    problem: FixedPeriodProblem, plane: CurvePlane, settings: Settings | None = None, progress: bool = False
) -> Branch:
    """The homoclinic curve in ``plane`` traced by the fixed-period ``problem`` from its start orbit
    (:func:`~flutter_casadi.periodic.curves.cycle_bifurcation_curve` builds it for a HOM point).

    The long-period orbit is followed at fixed period ``T`` in both of the plane's parameters
    ``(q1, q2)``, both ways until the curve leaves a range or the corrector fails; the parameters
    approximate the homoclinic curve to ``O(exp(-lambda T))``. The curve's kind is ``HOM``; its points
    carry ``q1``, ``q2``, ``period`` and ``max_NAME``/``min_NAME``; the plane's marks are labelled UZ.
    Linear scales only.
    """
    if plane.scales != ("linear", "linear"):
        raise InputError("homoclinic curves are continued on linear scales only")
    indices = (problem.layout.parameter, problem.layout.period)
    label = "homoclinic curve" if progress else None
    curve = continue_curve(
        problem, problem.start, indices, plane, settings, corrector="newton", progress=label
    )
    curve.kind = "HOM"
    return curve
