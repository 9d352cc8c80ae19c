"""Two-parameter curves of equilibrium bifurcations (Hopf, fold) as continuation problems.

Free parameters ``q = (q1, q2)`` (each on its own scale, see :mod:`flutter_casadi.core.scales`).

Hopf curve, unknowns ``u = [y, q, v, kappa]`` (Roose-Hlavacek; ``kappa = omega^2``)::

    f(y, q) = 0,   (A^2 + kappa I) v = 0,   c . v - 1 = 0,   d . v = 0,        A = f_y

with ``c, d`` fixed per step from the previous point (``data``): ``v`` is one vector of the real
critical eigenspace. Through a Bogdanov-Takens point ``kappa`` changes sign and the curve goes on
as a curve of neutral saddles. Fold curve, unknowns ``u = [y, q, v]``::

    f(y, q) = 0,   A v = 0,   v0 . v - 1 = 0

Codimension-two test functions, located by the engine's secant search on the curve:
on Hopf curves BT (``kappa``), GH (first Lyapunov coefficient ``l1``), ZH (``det A`` without the
critical pair), HH (the Hopf test without the critical pair); on fold curves BT (``<w, v>``), CP
(``<w, B(v, v)>``) and ZH (the Hopf test without the zero eigenvalue), ``w`` the left null vector.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np

from ..core.branch import Branch, Point, SpecialPoint
from ..core.continuation import Settings, locate_on_branch
from ..core.curves import CurvePlane, continue_curve
from ..core.newton import jacobian_function, newton
from ..core.problem import ContinuationProblem, Event
from ..core.scales import check_scale, natural_expression, to_internal, to_natural
from ..errors import ConvergenceError, InputError
from ..model.ode import Model
from .defining_systems import bogdanov_takens_system, null_vector
from .normal_forms import lyapunov_coefficient, multilinear_forms
from .problem import hopf_test


class _Curve(ContinuationProblem):
    """Shared set-up: the vector field ``f(y, q)`` with two free parameters on their scales."""

    def __init__(self, model: Model, free: Sequence[str], params: Mapping[str, float], scales: Sequence[str]):
        if len(free) != 2 or free[0] == free[1]:
            raise InputError(f"a two-parameter curve needs two different parameters, got {list(free)}")
        for name, scale in zip(free, scales, strict=True):
            model.check_param(name)
            check_scale(name, scale, params.get(name, model.params[name]))
        self.model, self.scales = model, list(scales)
        self.params = model.parameter_dict(model.parameter_vector(params))
        self.parameters = list(free)
        self.state_names = list(model.states)
        n = model.n_states
        self.parameter_index = n
        y, q, p = ca.SX.sym("y", n), ca.SX.sym("q", 2), ca.SX.sym("p", 2)
        # f(y, p) in the natural parameters (for normal forms), f(y, p(q)) in the continued ones
        self.vector_field = ca.Function(
            "f", [y, p], [model.function(y, model.parameter_expression(self.params, free, p))]
        )
        self._natural_A = ca.Function("A", [y, p], [ca.jacobian(self.vector_field(y, p), y)])
        self._y, self._q = y, q
        self._f = self.vector_field(
            y, ca.vertcat(*(natural_expression(q[i], s) for i, s in enumerate(scales)))
        )
        self._A = ca.jacobian(self._f, y)
        self._jac = ca.Function("A", [y, q], [self._A])

    def weights(self) -> np.ndarray:
        """Arclength in the states and parameters only: the auxiliary unknowns (eigenvector,
        ``kappa``) have their own scales and would otherwise dictate the step."""
        w = np.zeros(self.n_unknowns)
        w[: self.model.n_states + 2] = 1.0
        return w

    def report_value(self, index: int, value: float) -> float:
        i = index - self.model.n_states
        return to_natural(value, self.scales[i]) if i in (0, 1) else value

    def natural(self, u: np.ndarray) -> np.ndarray:
        n = self.model.n_states
        return np.array([to_natural(u[n + i], s) for i, s in enumerate(self.scales)])

    def internal(self, values: Sequence[float]) -> np.ndarray:
        return np.array([to_internal(v, s) for v, s in zip(values, self.scales, strict=True)])

    def size(self, u: np.ndarray) -> float:
        """0: a two-parameter curve is stepped at its own resolution (``ds_max``), not relative to the
        solution's size, and not ended by its growth."""
        return 0.0

    def unknown_name(self, index: int) -> str:
        n = self.model.n_states
        if index < n:
            return self.state_names[index]
        return self.parameters[index - n] if index < n + 2 else f"u[{index}]"

    def eigenvalues(self, u: np.ndarray) -> np.ndarray:
        n = self.model.n_states
        return np.linalg.eigvals(np.array(self._jac(u[:n], u[n : n + 2])))

    def _values(self, u: np.ndarray) -> dict[str, float]:
        n = self.model.n_states
        p = self.natural(u)
        return {
            self.parameters[0]: p[0],
            self.parameters[1]: p[1],
            **dict(zip(self.state_names, map(float, u[:n]), strict=True)),
        }

    def special_point(self, event: Event, index: int) -> SpecialPoint:
        n = self.model.n_states
        u = event.u
        params = {**self.params, **dict(zip(self.parameters, self.natural(u), strict=True))}
        return SpecialPoint(
            event.type,
            index,
            params,
            u[:n].copy(),
            {"eigenvalues": self.eigenvalues(u), **event.data},
            u.copy(),
        )

    def locate(self, name: str, before: Point, after: Point, tangent: np.ndarray, guess: np.ndarray):
        found = locate_on_branch(self, lambda x: self.test_value(name, x), before.u, after.u)
        if found is None:
            return None
        if name == "BT":
            return self._refine_bogdanov_takens(found[0])
        return Event(name, *found)

    def _refine_bogdanov_takens(self, u: np.ndarray) -> Event:
        """Newton on the Jordan-chain system from the curve's estimate (the curve is singular there)."""
        n = self.model.n_states
        y, q = u[:n], self.natural(u)
        A = self._natural_jacobian(y, q)
        v1 = null_vector(A)
        v2 = np.linalg.lstsq(A, v1, rcond=None)[0]
        v2 -= np.dot(v1, v2) * v1
        try:
            z = newton(
                jacobian_function(bogdanov_takens_system(self.vector_field, v1)),
                np.concatenate([y, q, v1, v2]),
                1e-11,
                1e-13,
                40,
                "Bogdanov-Takens",
            ).x
        except ConvergenceError as exc:
            return Event("BT", u, False, {"note": str(exc)})
        located = u.copy()
        located[:n] = z[:n]
        located[n : n + 2] = self.internal(z[n : n + 2])
        if self.kind == "HB":
            located[-1] = 0.0  # kappa = omega^2 vanishes at BT
        return Event("BT", located, True)

    def _natural_jacobian(self, y: np.ndarray, q: np.ndarray) -> np.ndarray:
        return np.array(self._natural_A(y, q))

    def test_value(self, name: str, u: np.ndarray) -> float:
        raise NotImplementedError


class HopfCurve(_Curve):
    """The Hopf curve through a located HB point, in two parameters."""

    kind = "HB"
    test_names = ("BT", "GH", "ZH", "HH")

    def __init__(self, model, free, params, scales, state, eigenvector, omega):
        super().__init__(model, free, params, scales)
        n = model.n_states
        v, kappa = ca.SX.sym("v", n), ca.SX.sym("kappa")
        data = ca.SX.sym("data", 2 * n)
        c, d = data[:n], data[n:]
        g = ca.vertcat(self._f, self._A @ (self._A @ v) + kappa * v, ca.dot(c, v) - 1, ca.dot(d, v))
        self.residual = ca.Function("G", [ca.vertcat(self._y, self._q, v, kappa), data], [g])
        self._finish()
        a = np.real(eigenvector)
        q0 = self.internal([params.get(p, model.params[p]) for p in free])
        self.u0 = np.concatenate([state, q0, a / np.dot(a, a), [omega**2]])
        self._data = self._references(self.u0)

    def _references(self, u: np.ndarray) -> np.ndarray:
        n = self.model.n_states
        v = u[n + 2 : 2 * n + 2]
        Av = np.array(self._jac(u[:n], u[n : n + 2])) @ v
        d = Av - np.dot(Av, v) / np.dot(v, v) * v
        return np.concatenate([v / np.dot(v, v), d / max(np.linalg.norm(d), 1e-300)])

    def data(self) -> np.ndarray:
        return self._data

    def accept(self, u, tangent):
        self._data = self._references(u)
        return u, tangent

    def point(self, u: np.ndarray) -> Point:
        kappa = float(u[-1])
        values = {**self._values(u), "kappa": kappa, "omega": float(np.sqrt(kappa)) if kappa > 0 else np.nan}
        return Point(u=np.array(u, float), values=values, spectrum=self.eigenvalues(u))

    def test_functions(self, point: Point, tangent: np.ndarray) -> dict[str, float]:
        return {name: self.test_value(name, point.u) for name in self.test_names}

    def test_value(self, name: str, u: np.ndarray) -> float:
        kappa = float(u[-1])
        if name == "BT":
            return kappa
        if kappa <= 0:
            return np.nan  # on the neutral-saddle part of the curve only BT is defined
        n = self.model.n_states
        if name == "GH":
            return lyapunov_coefficient(self.vector_field, u[:n], self.natural(u))[0]
        others = _without(self.eigenvalues(u), [1j * np.sqrt(kappa), -1j * np.sqrt(kappa)])
        if others.size == 0:
            return 1.0  # a planar system has no further eigenvalues to cross
        if name == "ZH":
            return float(
                np.real(np.prod(others / np.maximum(np.abs(others), 1e-300))) * np.min(np.abs(others))
            )
        return hopf_test(others)

    def special_point(self, event: Event, index: int) -> SpecialPoint:
        sp_ = super().special_point(event, index)
        if event.u[-1] >= 0:  # on the neutral-saddle part there is no frequency
            sp_.data["omega"] = float(np.sqrt(event.u[-1]))
        return sp_


class FoldCurve(_Curve):
    """The fold (LP) curve through a located LP point, in two parameters."""

    kind = "LP"
    test_names = ("BT", "CP", "ZH")

    def __init__(self, model, free, params, scales, state):
        super().__init__(model, free, params, scales)
        n = model.n_states
        v, v0 = ca.SX.sym("v", n), ca.SX.sym("v0", n)
        g = ca.vertcat(self._f, self._A @ v, ca.dot(v0, v) - 1)
        self.residual = ca.Function("G", [ca.vertcat(self._y, self._q, v), v0], [g])
        self._finish()
        q0 = self.internal([params.get(p, model.params[p]) for p in free])
        A = np.array(self._jac(state, q0))
        null = np.linalg.svd(A)[2][-1]
        self.u0 = np.concatenate([state, q0, null])
        self._data, self._w = null.copy(), np.linalg.svd(A)[0][:, -1]

    def data(self) -> np.ndarray:
        return self._data

    def accept(self, u, tangent):
        n = self.model.n_states
        v = u[n + 2 :]
        self._data = v / np.dot(v, v)
        self._w = self._left_null(u)
        return u, tangent

    def _left_null(self, u: np.ndarray) -> np.ndarray:
        n = self.model.n_states
        w = np.linalg.svd(np.array(self._jac(u[:n], u[n : n + 2])))[0][:, -1]
        return w if np.dot(w, self._w) >= 0 else -w

    def point(self, u: np.ndarray) -> Point:
        return Point(u=np.array(u, float), values=self._values(u), spectrum=self.eigenvalues(u))

    def test_functions(self, point: Point, tangent: np.ndarray) -> dict[str, float]:
        return {name: self.test_value(name, point.u) for name in self.test_names}

    def test_value(self, name: str, u: np.ndarray) -> float:
        n = self.model.n_states
        v = u[n + 2 :] / np.linalg.norm(u[n + 2 :])
        w = self._left_null(u)
        if name == "BT":
            return float(np.dot(w, v))
        if name == "CP":
            _, B, _ = multilinear_forms(self.vector_field)
            return float(np.dot(w, np.asarray(B(u[:n], self.natural(u), v, v)).ravel()))
        return hopf_test(_without(self.eigenvalues(u), [0.0]))


def _without(eigenvalues: np.ndarray, targets: Sequence[complex]) -> np.ndarray:
    """The eigenvalues with the one nearest each target removed."""
    rest = list(eigenvalues)
    for t in targets:
        rest.pop(int(np.argmin([abs(e - t) for e in rest])))
    return np.array(rest)


def bifurcation_curve(
    model: Model,
    point: SpecialPoint,
    plane: CurvePlane,
    settings: Settings | None = None,
    progress: bool = False,
) -> Branch:
    """Continue the HB, LP or (pitchfork) BP ``point`` of a one-parameter branch in ``plane``.

    The curve is traced both ways from the point until it leaves one of the plane's ranges, closes,
    or the corrector fails; the plane's marks (values of its second parameter) are labelled UZ.
    """
    free, scales = plane.free, plane.scales
    params = dict(point.params)
    if point.type == "HB":
        problem: _Curve = HopfCurve(
            model, free, params, scales, point.state, point.data["eigenvector"], point.data["omega"]
        )
    elif point.type in ("LP", "BP"):
        # the fold system (f = 0, f_y v = 0) also holds at a pitchfork of a symmetric branch, where it
        # continues the curve of singular Jacobians: the pitchfork curve
        problem = FoldCurve(model, free, params, scales, point.state)
        problem.kind = point.type
    else:
        raise InputError(f"cannot continue a {point.type} point in two parameters (HB, LP or BP)")
    n = model.n_states
    label = f"{point.type} curve" if progress else None
    return continue_curve(problem, problem.u0, (n, n + 1), plane, settings, progress=label)
