"""The residual problem that the continuation engine follows: ``G(u) = 0``, ``G: R^(n+1) -> R^n``.

Every problem kind (equilibria, periodic orbits, defining systems of bifurcations) is a subclass of
:class:`ContinuationProblem`: it supplies the residual as a CasADi Function of the unknowns ``u``
(which contain exactly one free continuation parameter, at ``parameter_index``, and ``data``) and, optionally,
stability, test functions and the location of special points. The engine
(:mod:`flutter_casadi.core.continuation`) does all stepping, step control, event detection and output,
and knows nothing of what ``u`` means.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .branch import Point, SpecialPoint, Stop
from .evaluation import Evaluator, as_csc
from .sparse import DENSE_LIMIT, with_row

IPOPT_FALLBACK_UNKNOWNS = 2000  # above this, the "auto" corrector does not fall back to IPOPT


@dataclass
class Event:
    """A special point found by a test function's sign change between two points.

    ``u`` is the located point (``located=True`` when refined by its defining system to solver
    tolerance). ``data`` goes into the :class:`~flutter_casadi.core.branch.SpecialPoint`.
    """

    type: str
    u: np.ndarray
    located: bool
    data: dict[str, Any] = field(default_factory=dict)


class ContinuationProblem:
    """Base class for ``G(u) = 0`` with one free parameter among ``n + 1`` unknowns.

    Subclasses set ``self.residual`` (a CasADi Function ``(u, data) -> G``, with ``u`` and ``G``
    dense columns of sizes ``n + 1`` and ``n``, and ``data`` the numbers returned by :meth:`data`,
    e.g. a mesh or a reference orbit that :meth:`accept` may change) in ``__init__`` and call
    :meth:`_finish`; they override the hooks below as their kind needs.

    Attributes:
        kind: the Branch kind (``"equilibrium"``, ``"periodic"``, ...).
        parameters: names of the free parameter(s) carried in ``u`` (output columns).
        parameter_index: index in ``u`` of the continuation parameter (bounds, LP test).
        params: every parameter's value at the start (the branch's record; the free ones vary).
        state_names: the model's state names (the branch's record).
        test_names: names of the test functions :meth:`test_functions` returns; a sign change of
            test ``NAME`` between accepted points is an event passed to :meth:`locate`.
        uses_determinant: whether the tests need ``point.info["augmented_det_sign"]``, the sign of
            ``det [G_u; (W t)^T]`` (a branch point test; it costs a factorisation per point).
        ipopt_fallback: whether the ``"auto"`` corrector may fall back to IPOPT after repeated Newton
            failures.
        lu_options: SuperLU's options for ``[G_u; row^T]`` (``splu``'s keywords over
            :data:`~flutter_casadi.core.newton.LU_DEFAULTS`: minimum degree ordering, partial pivoting).
    """

    kind: str = "problem"
    parameters: list[str]
    parameter_index: int
    residual: ca.Function
    params: Mapping[str, float] = MappingProxyType({})
    state_names: Sequence[str] = ()
    test_names: tuple[str, ...] = ()
    uses_determinant: bool = False  # the engine puts sign det [G_u; t^T] in point.info (BP tests)
    lu_options: Mapping[str, Any] = MappingProxyType({})

    def _finish(self) -> None:
        """Check the sizes and build the exact sparse Jacobian ``G_u`` from ``self.residual``."""
        self.n_unknowns = self.residual.size1_in(0)
        self.n_equations = self.residual.size1_out(0)
        if self.n_unknowns != self.n_equations + 1:
            raise ValueError(
                f"{type(self).__name__}: {self.n_equations} equations in {self.n_unknowns} unknowns; "
                "a continuation problem needs n equations in n + 1 unknowns"
            )
        sym = self.symbol_type
        u, data = sym.sym("u", self.n_unknowns), sym.sym("data", self.residual.size1_in(1))
        self.jacobian = ca.Function("G_u", [u, data], [ca.jacobian(self.residual(u, data), u)])

    @property
    def symbol_type(self) -> type:
        """``ca.SX`` or ``ca.MX``: the symbol kind of ``residual``, for building derived functions."""
        return ca.SX if self.residual.is_a("SXFunction") else ca.MX

    def data(self) -> np.ndarray:
        """The numbers the residual depends on besides ``u`` (a mesh, a reference orbit); default none
        (zeros of the residual's data size, one read-only array)."""
        return self._no_data

    @cached_property
    def _no_data(self) -> np.ndarray:
        zeros = np.zeros(self.residual.size1_in(1))
        zeros.flags.writeable = False
        return zeros

    # --- evaluation -------------------------------------------------------------------------
    @cached_property
    def evaluators(self) -> tuple[Evaluator, Evaluator]:
        """Fast numeric calls of ``residual`` and ``jacobian`` (bound on first use); the Jacobian of
        a small problem (up to :data:`~flutter_casadi.core.sparse.DENSE_LIMIT` unknowns) as a dense
        array, which the solvers factorise dense anyway."""
        small = self.n_unknowns <= DENSE_LIMIT
        return Evaluator(self.residual), Evaluator(self.jacobian, dense=small)

    def G(self, u: np.ndarray) -> np.ndarray:
        """The residual at ``u``."""
        return self.evaluators[0](u, self.data())[0]

    def G_u(self, u: np.ndarray) -> sp.csc_matrix:
        """The exact sparse Jacobian ``dG/du`` at ``u`` (``n x (n + 1)``)."""
        return as_csc(self.evaluators[1](u, self.data())[0])

    @property
    def ipopt_fallback(self) -> bool:
        """Whether the ``"auto"`` corrector may try IPOPT: up to :data:`IPOPT_FALLBACK_UNKNOWNS` unknowns.

        IPOPT's exact Hessian of a large residual costs more to build than halving the step saves
        (a 4806-unknown collocation system: 36 s to build, 9 s a solve, against 5 ms a Newton step);
        larger problems rely on the step halving alone. Below it IPOPT still pays: on the figure 12
        bowtie family (1286 unknowns) it carries the family on toward the homoclinic orbit where
        Newton alone stops (period 1.8 instead of 2.8).
        """
        return self.n_unknowns <= IPOPT_FALLBACK_UNKNOWNS

    @cached_property
    def _second_derivative(self) -> ca.Function:
        sym = self.symbol_type
        u, data = sym.sym("u", self.n_unknowns), sym.sym("data", self.residual.size1_in(1))
        v, w = sym.sym("v", self.n_unknowns), sym.sym("w", self.n_unknowns)
        G = self.residual(u, data)
        return ca.Function("G_uu", [u, data, v, w], [ca.jtimes(ca.jtimes(G, u, v), u, w)])

    def second_derivative(self, u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        """``G_uu(u)[v, w]``, exact (forward over forward mode on ``residual``): branch switching."""
        return np.asarray(self._second_derivative(u, self.data(), v, w)).ravel()

    def bordered_jacobian(self, u: np.ndarray, row: np.ndarray) -> sp.csc_matrix | np.ndarray:
        """``[G_u(u); row^T]``, square: the matrix of the corrector and the tangent (sparse CSC; a
        dense array for small problems, see :attr:`evaluators`)."""
        return with_row(self.evaluators[1](u, self.data())[0], row)

    @property
    def structure(self) -> tuple | None:
        """A key shared by the problems whose ``residual`` has the same graph (so that solvers built on
        it, the IPOPT corrector, are reused), or None: nothing shared."""
        return None

    @property
    def parameter_indices(self) -> tuple[int, ...]:
        """Indices in ``u`` of the free parameters (a bound on one is the end of its range): by
        default ``len(parameters)`` consecutive ones from ``parameter_index``."""
        return tuple(range(self.parameter_index, self.parameter_index + len(self.parameters)))

    def unknown_name(self, index: int) -> str:
        """A readable name of unknown ``index`` (for messages)."""
        return self.parameters[0] if index == self.parameter_index else f"u[{index}]"

    def report_value(self, index: int, value: float) -> float:
        """Unknown ``index``'s value as a user reads it (undoing a log scale, say)."""
        return value

    def weights(self) -> np.ndarray:
        """Per-unknown weights of the arclength inner product (default: all ones)."""
        return np.ones(self.n_unknowns)

    # --- hooks ------------------------------------------------------------------------------
    def point(self, u: np.ndarray) -> Point:
        """The :class:`Point` for a converged ``u``: output values, stability, spectrum."""
        return Point(u=np.array(u, dtype=float), values={self.parameters[0]: float(u[self.parameter_index])})

    def test_functions(self, point: Point, tangent: np.ndarray) -> dict[str, float]:
        """Test-function values at an accepted point (keys from ``test_names``)."""
        return {}

    def locate(
        self, name: str, before: Point, after: Point, tangent: np.ndarray, guess: np.ndarray
    ) -> Event | None:
        """Refine the event of test ``name`` that changed sign between ``before`` and ``after``.

        ``guess`` is the engine's secant interpolation of the zero. Return ``None`` to reject it
        (e.g. a neutral saddle, not a Hopf point).
        """
        return Event(type=name, u=guess, located=False)

    def special_point(self, event: Event, index: int) -> SpecialPoint:
        """The :class:`SpecialPoint` of a located event (with the problem's data filled in)."""
        raise NotImplementedError

    def accept(self, u: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Called after each accepted step; may remesh or update references. Returns ``(u, tangent)``."""
        return u, tangent

    def size(self, u: np.ndarray) -> float:
        """The solution's size: ``max |u_i|`` over the unknowns but the free parameters (the engine's
        steps may grow to a fraction of it; growing a million times from the start ends the branch)."""
        mask = np.ones(u.size, bool)
        mask[list(self.parameter_indices)] = False
        return float(np.max(np.abs(u[mask]), initial=0.0))

    def on_current(self, point: Point) -> np.ndarray:
        """``point.u`` in the problem's current discretisation (a remeshed orbit family interpolates it)."""
        return point.u

    def refine(self, u: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """A finer discretisation of the solution ``u`` and its tangent, tried after the corrector
        failed repeatedly from ``u`` (:data:`~flutter_casadi.core.continuation.REFINE_AFTER`), or None:
        there is none (the default)."""
        return None

    def restart(self) -> None:
        """Return to the state the problem had at the start of the branch (references, mesh): called
        before each half of a branch traced both ways
        (:func:`~flutter_casadi.core.continuation.continue_branch`)."""

    def end_of_branch(self, u: np.ndarray) -> Stop | None:
        """Why the corrected point ``u`` ends the branch (it is not accepted), or None to go on."""
        return None

    def bound_excess(self, u: np.ndarray) -> tuple[Callable[[np.ndarray], float], str] | None:
        """Where the corrected point ``u`` is past a bound on a function of the solution (an orbit's
        largest ``|y_s|``): that function less the bound (zero on the bound, positive past it) and
        the bound's name; None within every bound. The engine ends the branch on the bound, located
        between the last point and ``u``."""
        return None

    def inadmissible(self, u: np.ndarray) -> str | None:
        """Why ``u``, a converged correction, is no point of the branch though it solves the equations
        (an orbit of non-positive period), or None; the engine then rejects the step."""
        return None
