"""The Model: an autonomous ODE y' = f(y, p) as a CasADi SX graph.

A model is a list of state names, an ordered dict of named parameters with their datum values, and a
right-hand side ``rhs(y, p)`` that receives the state as an SX column and the parameters as a dict of
SX scalars by name and returns the time derivatives. Everything numerical downstream (equilibria,
collocation, defining systems, generated C) is built from the one SX expression :meth:`Model.expression`.

Second-order mechanical systems ``M X'' + C X' + K X + Fnl(X, X') = F(X, X')`` are written with
:func:`second_order`, which returns the first-order form ``Y = [X, X']``,
``Y' = [X', M^-1 (F - Fnl - C X' - K X)]``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import ModelError  # defined with the other errors, so that it needs no CasADi

Rhs = Callable[[ca.SX, Mapping[str, ca.SX]], "ca.SX | Sequence[ca.SX]"]


@dataclass(frozen=True, eq=False)
class Model:
    """An autonomous ODE ``y' = rhs(y, p)``.

    Attributes:
        name: model name, as the CLI knows it.
        states: state names, in the order of ``y``.
        params: parameter names with their datum (default) values, in the order of the vector ``p``.
        rhs: ``rhs(y, p) -> list or SX column`` of ``len(states)`` time derivatives.
        description: one line for ``flutter-track models``.
        units: optional units by state or parameter name (for headers and help).
        mode_labels: optional ``(eigenvalues, vectors, params) -> names`` naming modes the way the
            field names them (whirl direction, dominant DoF with mass weighting, ...); linear
            sweeps use it at their first value instead of the plain dominant-DoF rule.
    """

    name: str
    states: Sequence[str]
    params: Mapping[str, float]
    rhs: Rhs
    description: str = ""
    units: Mapping[str, str] = field(default_factory=dict)
    mode_labels: Callable[[np.ndarray, np.ndarray, Mapping[str, float]], list[str]] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "states", tuple(self.states))
        object.__setattr__(self, "params", {k: float(v) for k, v in self.params.items()})
        if not self.states:
            raise ModelError(f"model {self.name!r} has no states")
        if len(set(self.states)) != len(self.states):
            raise ModelError(f"model {self.name!r} has repeated state names")
        clash = set(self.states) & set(self.params)
        if clash:
            raise ModelError(f"model {self.name!r}: names used as state and parameter: {sorted(clash)}")
        _ = self.expression  # build once, so that a malformed rhs fails here

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(self.params)

    @cached_property
    def symbols(self) -> tuple[ca.SX, ca.SX]:
        """The SX symbols ``(y, p)``: state column and parameter vector in ``params`` order."""
        return ca.SX.sym("y", self.n_states), ca.SX.sym("p", len(self.params))

    @cached_property
    def expression(self) -> ca.SX:
        """The SX column ``f(y, p)``."""
        y, p = self.symbols
        pdict = {name: p[i] for i, name in enumerate(self.params)}
        out = self.rhs(y, pdict)
        if isinstance(out, (list, tuple)):
            out = ca.vertcat(*out)
        out = ca.SX(out)
        if out.shape != (self.n_states, 1):
            raise ModelError(
                f"model {self.name!r}: rhs returned shape {out.shape}, expected ({self.n_states}, 1)"
            )
        return out

    @cached_property
    def function(self) -> ca.Function:
        """``f(y, p) -> dy/dt`` as a CasADi Function."""
        y, p = self.symbols
        return ca.Function("f", [y, p], [self.expression], ["y", "p"], ["dydt"])

    @cached_property
    def jacobian(self) -> ca.Function:
        """``(f_y, f_p)(y, p)``: the exact state and parameter Jacobians."""
        y, p = self.symbols
        f = self.expression
        return ca.Function(
            "jac_f", [y, p], [ca.jacobian(f, y), ca.jacobian(f, p)], ["y", "p"], ["f_y", "f_p"]
        )

    @cached_property
    def divergence(self) -> ca.Function:
        """``tr f_y(y, p)``, the divergence of the vector field (columns of ``y`` are evaluated each)."""
        y, p = self.symbols
        return ca.Function("div_f", [y, p], [ca.trace(ca.jacobian(self.expression, y))], ["y", "p"], ["div"])

    def parameter_vector(self, overrides: Mapping[str, float] | None = None) -> np.ndarray:
        """The vector ``p`` in ``params`` order: datum values with ``overrides`` applied."""
        values = dict(self.params)
        for name, value in (overrides or {}).items():
            self.check_param(name)
            values[name] = float(value)
        return np.array([values[n] for n in self.params], dtype=float)

    def parameter_expression(self, values: Mapping[str, float], free: Sequence[str], q: ca.SX) -> ca.SX:
        """The parameter vector as SX: ``values`` (datum where absent) with ``free[i]`` set to ``q[i]``."""
        base = self.parameter_vector({k: v for k, v in values.items() if k in self.params})
        entries = [ca.SX(v) for v in base]
        for i, name in enumerate(free):
            entries[self.check_param(name)] = q[i]
        return ca.vertcat(*entries)

    def parameter_dict(self, p: Sequence[float]) -> dict[str, float]:
        """``{name: value}`` from a parameter vector."""
        return {n: float(v) for n, v in zip(self.params, p, strict=True)}

    def check_param(self, name: str) -> int:
        """Index of parameter ``name``; :class:`ModelError` naming the known ones if unknown."""
        return named_index(self.name, "parameter", list(self.params), name)

    def state_index(self, name: str) -> int:
        """Index of state ``name``; :class:`ModelError` if unknown."""
        return named_index(self.name, "state", list(self.states), name)

    def __call__(self, y: Sequence[float], p: Sequence[float]) -> np.ndarray:
        """Evaluate ``f(y, p)`` numerically."""
        return np.asarray(self.function(y, p)).ravel()

    def is_odd(self, params: Mapping[str, float] | None = None, trials: int = 3) -> bool:
        """Whether ``f(-y, p) = -f(y, p)`` (Z2 symmetry) at ``params``, checked at random states."""
        rng = np.random.default_rng(0)
        p = self.parameter_vector(params)
        for _ in range(trials):
            y = rng.normal(size=self.n_states) * 0.1
            if not np.allclose(self(y, p), -self(-y, p), rtol=1e-10, atol=1e-12):
                return False
        return True


def named_index(model: str, what: str, names: Sequence[str], name: str) -> int:
    """Index of ``name`` among ``names`` (a model's states or parameters); :class:`ModelError`
    ``model 'MODEL' has no WHAT 'NAME' (known: ...)`` if it is not one."""
    try:
        return list(names).index(name)
    except ValueError:
        known = ", ".join(names)
        raise ModelError(f"model {model!r} has no {what} {name!r} (known: {known})") from None


def second_order(
    name: str,
    dofs: Sequence[str],
    params: Mapping[str, float],
    mass: Callable[[Mapping[str, ca.SX]], ca.SX],
    damping: Callable[[Mapping[str, ca.SX]], ca.SX],
    stiffness: Callable[[Mapping[str, ca.SX]], ca.SX],
    restoring: Callable[[ca.SX, ca.SX, Mapping[str, ca.SX]], ca.SX] | None = None,
    description: str = "",
    units: Mapping[str, str] | None = None,
    mode_labels: Callable[[np.ndarray, np.ndarray, Mapping[str, float]], list[str]] | None = None,
) -> Model:
    """A :class:`Model` from ``M X'' + C X' + K X + R(X, X') = 0``.

    ``mass``, ``damping``, ``stiffness`` map the parameter dict to square SX matrices; ``restoring``
    (optional) maps ``(X, X', p)`` to the nonlinear force column ``R``, which is how a freeplay law
    replaces a linear stiffness term (remove it from ``K``, add it to ``R``). Any aerodynamic or
    external force linear in the states belongs in ``C`` and ``K`` with its sign. The states are
    ``dofs`` followed by their rates, named ``NAME_dot``.
    """
    n = len(dofs)

    def rhs(y: ca.SX, p: Mapping[str, ca.SX]) -> ca.SX:
        x, v = y[:n], y[n:]
        force = ca.mtimes(damping(p), v) + ca.mtimes(stiffness(p), x)
        if restoring is not None:
            force = force + restoring(x, v, p)
        return ca.vertcat(v, -ca.solve(ca.SX(mass(p)), force))

    return Model(
        name=name,
        states=[*dofs, *(f"{d}_dot" for d in dofs)],
        params=params,
        rhs=rhs,
        description=description,
        units=dict(units or {}),
        mode_labels=mode_labels,
    )
