"""Periodic orbits of piecewise-smooth models as multi-segment boundary-value problems.

An orbit with the *signature* ``(r_1, s_1), ..., (r_K, s_K)`` runs in region ``r_k`` for a time
``tau_k`` and ends segment ``k`` on the switching surface ``s_k`` (the last one closes the orbit).
Each segment is collocated in its own region's smooth field, on its own mesh of ``N`` uniform
intervals of ``m`` Gauss-Legendre points (the scheme of :mod:`.collocation.scheme`); in the scaled
state ``z = y / scale`` and the local time ``t = tau_k x``, ``x`` in ``[0, 1]``::

    z_k' = tau_k f_{r_k}(scale z_k, p) / scale          (collocation, per segment)
    h_{s_k}(scale z_k(1)) / scale_i = 0                  (the event at each segment's end)
    z_{k+1}(0) = z_k(1),   z_1(0) = z_K(1)              (continuity and periodicity)

``n (N m + 1) K + K + 1`` unknowns (profiles, durations in units of the start period, the parameter)
in ``n (N m + 1) K + K`` equations: the events fix the phase. An orbit in one region without
crossings (``K = 1``, no surface) takes the integral phase condition ``int <z, z_ref'> = 0``
instead of the event.

Stability: the monodromy ``M = S_K Phi_K ... S_1 Phi_1`` with ``Phi_k`` the product of the condensed
transfer matrices of segment ``k``'s intervals (:mod:`.collocation.floquet`) and ``S_k`` the saltation
matrix of crossing ``k`` (:func:`~flutter_casadi.simulation.saltation.saltation_matrix`).

Test functions: ``LPC`` (the tangent's parameter component), ``PD`` and ``NS`` from the
multipliers, and grazing ``GR``: a segment's duration through zero (the orbit leaves the surface
it crossed: two crossings merge at a tangency), or the smallest interior local minimum of a
segment's distance to a surface bounding its region through zero (the orbit touches a new surface).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core.branch import Point, SpecialPoint, Stop, StopReason
from ..core.continuation import locate_on_branch
from ..core.newton import jacobian_function, newton
from ..core.problem import ContinuationProblem, Event
from ..core.sparse import solve_sparse
from ..errors import ConvergenceError, InputError
from ..model.piecewise import PiecewiseModel
from ..simulation.saltation import saltation_matrix
from .collocation.floquet import product_eigenvalues, transfer_matrices, trivial_index
from .collocation.scheme import scheme_of

MARGIN_TOLERANCE = 1e-9  # scaled: an interior margin below minus this is past a grazing
COLLAPSE = 0.05  # an orbit whose extent fell to this fraction of the start's has collapsed


@dataclass(frozen=True)
class Signature:
    """The regions of an orbit's segments and the surface crossed at the end of each (None: a
    one-region orbit without crossings)."""

    regions: tuple[str, ...]
    surfaces: tuple[str | None, ...]

    def __post_init__(self) -> None:
        if len(self.regions) != len(self.surfaces) or not self.regions:
            raise InputError("a signature needs one surface per segment")
        if None in self.surfaces and len(self.regions) != 1:
            raise InputError("only a one-segment orbit may have no crossing")

    @property
    def crossings(self) -> bool:
        return self.surfaces[0] is not None


class SegmentedOrbitProblem(ContinuationProblem):
    """A family of segmented periodic orbits in the parameter ``param`` (see the module docstring).

    Args:
        pmodel: the piecewise-smooth model.
        signature: regions and end surfaces of the segments.
        param: the continuation parameter.
        params: the other parameters (over the datum).
        profiles: the start orbit: one array ``(N m + 1, n)`` of node states per segment.
        durations: the start durations ``tau_k``.
        ncol: collocation points per interval.
    """

    kind = "periodic"

    def __init__(
        self,
        pmodel: PiecewiseModel,
        signature: Signature,
        param: str,
        params: Mapping[str, float],
        profiles: Sequence[np.ndarray],
        durations: Sequence[float],
        ncol: int = 4,
    ):
        self.model, self.signature, self.ncol = pmodel, signature, ncol
        self.scheme = scheme_of(ncol)
        self.parameters = [param]
        self.params = {**pmodel.params, **params}
        self.state_names = list(pmodel.states)
        n, K = pmodel.n_states, len(signature.regions)
        self.n, self.K = n, K
        self.intervals = [(len(z) - 1) // ncol for z in profiles]
        if any(N * ncol + 1 != len(z) for N, z in zip(self.intervals, profiles, strict=True)):
            raise InputError("each profile needs N m + 1 node states")
        extent = np.max(np.abs(np.vstack(profiles)), axis=0)
        self.scale = np.maximum(extent, 1e-6 * extent.max())
        self.time_scale = float(np.sum(durations))
        sizes = [(N * ncol + 1) * n for N in self.intervals]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.tau_index = int(self.offsets[-1])
        self.parameter_index = self.tau_index + K
        self._reference = np.zeros(max(sizes[0], 1))
        self.residual = self._build()
        self._finish()
        self.u0 = self.pack(profiles, durations, self.params[param])
        self._set_reference(self.u0)
        self.test_names = ("LPC", "PD", "NS", *(f"GR{k}" for k in range(K)), *(f"GRI{k}" for k in range(K)))
        self.grazed = False

    # --- layout -------------------------------------------------------------------------------
    def pack(self, profiles: Sequence[np.ndarray], durations: Sequence[float], value: float) -> np.ndarray:
        """``u`` from node states per segment, durations and the parameter's value."""
        parts = [(np.asarray(z) / self.scale).ravel() for z in profiles]
        return np.concatenate([*parts, np.asarray(durations) / self.time_scale, [value]])

    def profile(self, u: np.ndarray, k: int) -> np.ndarray:
        """Segment ``k``'s node states ``(N m + 1, n)`` (unscaled)."""
        return u[self.offsets[k] : self.offsets[k + 1]].reshape(-1, self.n) * self.scale

    def durations(self, u: np.ndarray) -> np.ndarray:
        return u[self.tau_index : self.tau_index + self.K] * self.time_scale

    def parameter_values(self, u: np.ndarray) -> dict[str, float]:
        return {**self.params, self.parameters[0]: float(u[self.parameter_index])}

    # --- the residual -------------------------------------------------------------------------
    def _region_function(self, region: str) -> ca.Function:
        """``(z, p) -> f_region(scale z, p) / scale``: the scaled field."""
        model = self.model.region(region).model
        z, p = ca.SX.sym("z", self.n), ca.SX.sym("p", len(model.params))
        f = model.function(ca.DM(self.scale) * z, p) / ca.DM(self.scale)
        return ca.Function(f"scaled_{region}", [z, p], [f])

    def _interval_residual(self, F: ca.Function, nodes: ca.SX, h: ca.SX, p: ca.SX) -> ca.SX:
        """``sum_j D[c, j] z_j - h F(sum_j L[c, j] z_j)`` at each Gauss point ``c`` (nodes: n x (m + 1))."""
        D, L = ca.DM(self.scheme.derivatives), ca.DM(self.scheme.values)
        rows = []
        for c in range(self.ncol):
            zc = ca.mtimes(nodes, L[c, :].T)
            rows.append(ca.mtimes(nodes, D[c, :].T) - h * F(zc, p))
        return ca.vertcat(*rows)

    def _build(self) -> ca.Function:
        n, K, m = self.n, self.K, self.ncol
        u = ca.SX.sym("u", self.parameter_index + 1)
        data = ca.SX.sym("data", self._reference.size)
        model0 = self.model.regions[0].model
        p = model0.parameter_expression(self.params, self.parameters, u[self.parameter_index])
        taus = u[self.tau_index : self.tau_index + K] * self.time_scale
        equations, ends, starts = [], [], []
        fields = {r: self._region_function(r) for r in set(self.signature.regions)}
        for k, region in enumerate(self.signature.regions):
            Z = ca.reshape(u[self.offsets[k] : self.offsets[k + 1]], n, -1)  # columns: nodes
            N = self.intervals[k]
            for i in range(N):
                nodes = Z[:, i * m : (i + 1) * m + 1]
                equations.append(self._interval_residual(fields[region], nodes, taus[k] / N, p))
            starts.append(Z[:, 0])
            ends.append(Z[:, -1])
        for k in range(K):
            equations.append(ends[k] - starts[(k + 1) % K])
        if self.signature.crossings:
            surface_function = self.model.surface_function
            names = [s.name for s in self.model.surfaces]
            for k, surface in enumerate(self.signature.surfaces):
                s = names.index(surface)
                index = self.model.states.index(self.model.surface(surface).state)
                h = surface_function(ca.DM(self.scale) * ends[k], p)[s]
                equations.append(h / self.scale[index])
        else:  # one region, no crossings: the integral phase condition against the reference
            Z = u[self.offsets[0] : self.offsets[1]]
            equations.append(ca.dot(Z, data) / (len(self._reference) / n))
        return ca.Function("segmented_orbit", [u, data], [ca.vertcat(*equations)])

    def data(self) -> np.ndarray:
        return self._reference

    def _set_reference(self, u: np.ndarray) -> None:
        """The phase reference ``z_ref'`` at segment 1's nodes (one-region orbits only)."""
        if self.signature.crossings:
            return
        z = u[self.offsets[0] : self.offsets[1]].reshape(-1, self.n)
        region = self.model.region(self.signature.regions[0]).model
        p = region.parameter_vector(self.parameter_values(u))
        rates = np.array([region(zi * self.scale, p) / self.scale for zi in z])
        rates -= rates.mean(axis=0)
        self._reference = rates.ravel() / max(np.linalg.norm(rates), 1e-300)

    def weights(self) -> np.ndarray:
        w = np.ones(self.n_unknowns)
        w[: self.tau_index] = 1.0 / (self.tau_index / self.n)  # the profile counts as its mean square
        return w

    def accept(self, u: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._set_reference(u)
        self.grazed = self.grazed or not self.admissible(u)
        return u, tangent

    def admissible(self, u: np.ndarray) -> bool:
        """Whether ``u`` is a physical orbit: no negative duration, no segment beyond a surface of
        its region (both to ``MARGIN_TOLERANCE``, scaled)."""
        taus = u[self.tau_index : self.tau_index + self.K]
        return bool(np.all(taus > -MARGIN_TOLERANCE) and np.all(self.interior_margins(u) > -MARGIN_TOLERANCE))

    def amplitude(self, u: np.ndarray) -> float:
        """The orbit's largest scaled extent ``max_i (max z_i - min z_i)`` over the nodes."""
        z = u[: self.tau_index].reshape(-1, self.n)
        return float(np.max(z.max(axis=0) - z.min(axis=0)))

    def restart(self) -> None:
        self.grazed = False
        self._set_reference(self.u0)

    def end_of_branch(self, u: np.ndarray) -> Stop | None:
        if self.grazed:  # the previous point passed a grazing (located there): the family ends
            return Stop(StopReason.SPECIAL_POINT, "grazing: the signature changes here")
        if self.amplitude(u) < COLLAPSE * self.amplitude(self.u0):
            return Stop(StopReason.COLLAPSED, "the orbit shrank onto an equilibrium")
        return None

    # --- output -------------------------------------------------------------------------------
    def extremes(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(min, max)`` per state over the orbit, from each interval's collocation polynomial
        (the roots of its derivative in ``[0, 1]`` and its ends)."""
        C = self.scheme.power_coefficients  # (m + 1, m + 1): l_j = sum_k C[j, k] z^k
        m = self.ncol
        lo, hi = np.full(self.n, np.inf), np.full(self.n, -np.inf)
        for k in range(self.K):
            Y = self.profile(u, k)
            for i in range(self.intervals[k]):
                coef = C.T @ Y[i * m : (i + 1) * m + 1]  # (m + 1, n): coefficients of z^0..z^m
                for s in range(self.n):
                    poly = np.polynomial.Polynomial(coef[:, s])
                    roots = poly.deriv().roots()
                    z = np.concatenate([[0.0, 1.0], roots[(abs(roots.imag) < 1e-12)].real])
                    z = z[(z >= 0) & (z <= 1)]
                    values = poly(z)
                    lo[s], hi[s] = min(lo[s], values.min()), max(hi[s], values.max())
        return lo, hi

    def monodromy_factors(self, u: np.ndarray) -> list[np.ndarray]:
        """``[Phi_1, S_1, ..., Phi_K, S_K]`` in scaled states (conjugate to the unscaled ones)."""
        n, m = self.n, self.ncol
        p = self.model.parameter_vector(self.parameter_values(u))
        taus = self.durations(u)
        factors = []
        for k, region in enumerate(self.signature.regions):
            jac = self._interval_jacobian(region)
            Z = u[self.offsets[k] : self.offsets[k + 1]].reshape(-1, n)
            N = self.intervals[k]
            blocks = np.array(
                [np.asarray(jac(Z[i * m : (i + 1) * m + 1].T, taus[k] / N, p)) for i in range(N)]
            )
            Phi = np.eye(n)
            for M_i in transfer_matrices(blocks, n):
                Phi = M_i @ Phi
            factors.append(Phi)
            if self.signature.crossings:
                after = self.signature.regions[(k + 1) % self.K]
                y = Z[-1] * self.scale
                f_before = self.model.vector_field(region, y, p) / self.scale
                f_after = self.model.vector_field(after, y, p) / self.scale
                normal = self.model.normal(self.signature.surfaces[k]) * self.scale
                factors.append(saltation_matrix(f_before, f_after, normal))
        return factors

    def _interval_jacobian(self, region: str) -> ca.Function:
        cache = self.__dict__.setdefault("_jacobians", {})
        if region not in cache:
            nodes = ca.SX.sym("nodes", self.n, self.ncol + 1)
            h, p = ca.SX.sym("h"), ca.SX.sym("p", len(self.model.params))
            r = self._interval_residual(self._region_function(region), nodes, h, p)
            cache[region] = ca.Function("interval_jacobian", [nodes, h, p], [ca.jacobian(r, ca.vec(nodes))])
        return cache[region]

    def multipliers(self, u: np.ndarray) -> np.ndarray:
        """The Floquet multipliers (eigenvalues of the monodromy with saltation): by the periodic
        Schur form, or of the formed product where that stalls (clustered multipliers at 1, as on
        the linear centre of a region at a Hopf value)."""
        factors = np.array(self.monodromy_factors(u))
        try:
            return product_eigenvalues(factors)
        except ConvergenceError:
            return np.linalg.eigvals(np.linalg.multi_dot(factors[::-1]) if len(factors) > 1 else factors[0])

    def point(self, u: np.ndarray) -> Point:
        lo, hi = self.extremes(u)
        taus = self.durations(u)
        values = {self.parameters[0]: float(u[self.parameter_index]), "period": float(taus.sum())}
        for name, a, b in zip(self.state_names, lo, hi, strict=True):
            values[f"max_{name}"], values[f"min_{name}"] = float(b), float(a)
        mu = self.multipliers(u)
        others = np.delete(mu, trivial_index(mu))
        point = Point(u=np.array(u), values=values, stable=bool(np.all(np.abs(others) < 1)), spectrum=mu)
        point.info["durations"] = taus
        point.info["interior_margins"] = self.interior_margins(u)
        return point

    def special_point(self, event: Event, index: int) -> SpecialPoint:
        point = self.point(event.u)
        lo, hi = self.extremes(event.u)
        data = {
            "period": point.values["period"],
            "max": dict(zip(self.state_names, hi.tolist(), strict=True)),
            "min": dict(zip(self.state_names, lo.tolist(), strict=True)),
            "multipliers": point.spectrum,
            "stable": point.stable,
            "durations": point.info["durations"].tolist(),
            "signature": list(self.signature.regions),
            **event.data,
        }
        state = self.profile(event.u, 0)[0]
        return SpecialPoint(event.type, index, self.parameter_values(event.u), state, data, event.u)

    # --- tests --------------------------------------------------------------------------------
    def interior_margins(self, u: np.ndarray) -> np.ndarray:
        """Per segment, the smallest value at an interior local minimum of ``sign_s h_s(y(t))`` over
        the surfaces ``s`` bounding its region (``inf``: no interior minimum): zero where the orbit
        touches a surface tangentially inside a segment."""
        p = self.model.parameter_vector(self.parameter_values(u))
        C, m = self.scheme.power_coefficients, self.ncol
        out = np.full(self.K, np.inf)
        h0 = self.model.surface_values(np.zeros(self.n), p)
        for k, region in enumerate(self.signature.regions):
            Y = self.profile(u, k)
            signs = self.model.region(region).signs
            for s_index, surface in enumerate(self.model.surfaces):
                if surface.name not in self.model.boundaries(region):
                    continue
                i_state = self.model.states.index(surface.state)
                sign = signs[surface.name]
                for i in range(self.intervals[k]):
                    coef = C.T @ Y[i * m : (i + 1) * m + 1, i_state]
                    poly = np.polynomial.Polynomial(sign * coef) + sign * h0[s_index]
                    d1 = poly.deriv()
                    for z in d1.roots():
                        if abs(z.imag) < 1e-12 and 0 < z.real < 1 and d1.deriv()(z.real) > 0:
                            out[k] = min(out[k], poly(z.real) / self.scale[i_state])
        return out

    def grazing_system(self, k: int) -> ca.Function:
        """``u -> [G(u) but segment k's event; n^T f(y_k(0)) / scale_i; tau_k]``: square, regular at
        the orbit whose segment ``k`` has shrunk to a point where it touches its surface (where the
        family's own system has a branch point: its segment ``k`` may vanish anywhere on the surface)."""
        cache = self.__dict__.setdefault("_grazing_systems", {})
        if k not in cache:
            u = ca.SX.sym("u", self.n_unknowns)
            G = self.residual(u, ca.DM(self.data()))
            event_row = self.n_equations - self.K + k
            surface = self.signature.surfaces[k]
            index = self.model.states.index(self.model.surface(surface).state)
            start = u[self.offsets[k] : self.offsets[k] + self.n]
            model = self.model.regions[0].model
            p = model.parameter_expression(self.params, self.parameters, u[self.parameter_index])
            rate = self._region_function(self.signature.regions[k])(start, p)[index]
            rows = [G[:event_row], G[event_row + 1 :], rate, u[self.tau_index + k]]
            cache[k] = jacobian_function(ca.Function("grazing", [u], [ca.vertcat(*rows)]))
        return cache[k]

    def locate_vanishing_segment(self, k: int, guess: np.ndarray) -> tuple[np.ndarray, float]:
        """The grazing orbit near ``guess`` where segment ``k`` vanishes (Newton on
        :meth:`grazing_system`), and the residual of the family's system there."""
        start = np.array(guess, dtype=float)
        start[self.tau_index + k] = 0.0
        u = newton(self.grazing_system(k), start, 1e-12, 1e-12, 20, "grazing").x
        return u, float(np.max(np.abs(self.G(u))))

    def tangent_component(self, u: np.ndarray, row: np.ndarray) -> float:
        """The parameter's component of the tangent at ``u`` (``[G_u; row^T] t = [0; 1]``): zero at a fold."""
        rhs = np.zeros(self.n_unknowns)
        rhs[-1] = 1.0
        t = solve_sparse(self.bordered_jacobian(u, row), rhs)
        return float(t[self.parameter_index] / np.linalg.norm(t))

    def test_functions(self, point: Point, tangent: np.ndarray) -> dict[str, float]:
        mu = point.spectrum
        others = np.delete(mu, trivial_index(mu))
        i, j = np.triu_indices(others.size, 1)
        tests = {
            "LPC": float(tangent[self.parameter_index]),
            "PD": float(np.prod(1.0 + others).real),
            "NS": float(np.prod(others[i] * others[j] - 1.0).real),  # also a neutral saddle: located, checked
        }
        taus = point.info["durations"] / self.time_scale
        margins = point.info["interior_margins"]
        for k in range(self.K):
            tests[f"GR{k}"] = float(taus[k]) if self.signature.crossings else 1.0
            tests[f"GRI{k}"] = float(margins[k]) if np.isfinite(margins[k]) else np.nan
        return tests

    def locate(self, name: str, before: Point, after: Point, tangent: np.ndarray, guess: np.ndarray):
        if name == "LPC":
            row = self.weights() * (after.u - before.u)

            def test(u):
                return self.tangent_component(u, row)

            kind, data = "LPC", {}
        elif name.startswith("GRI"):
            k = int(name[3:])

            def test(u):
                return float(self.interior_margins(u)[k])

            kind, data = "GR", {"grazing": "interior", "segment": k}
        elif name.startswith("GR"):
            k = int(name[2:])
            u, residual = self.locate_vanishing_segment(k, guess)
            data = {"grazing": "vanishing segment", "segment": k, "residual": residual}
            return Event("GR", u, residual < 1e-9, data)
        else:

            def test(u):
                return self.test_functions(self.point(u), tangent)[name]

            kind, data = name, {}
        found = locate_on_branch(self, test, before.u, after.u)
        if found is None:
            return None
        u, located = found
        return Event(kind, u, located, data)
