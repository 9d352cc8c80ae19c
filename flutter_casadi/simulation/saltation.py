"""The monodromy matrix of a piecewise-smooth periodic orbit: variational flows of the segments joined
by saltation matrices, and its check by finite differences of the event-located flow.

At a transversal crossing of the surface ``h(y) = 0`` (normal ``n = dh/dy``) from the field ``f-`` to
``f+``, a perturbation is mapped by the saltation matrix (Aizerman and Gantmakher)::

    S = I + (f+ - f-) n^T / (n^T f-)

so the monodromy of an orbit of segments ``k = 1..K`` (variational flows ``Phi_k``, crossing ``k``
at the end of segment ``k``) is ``M = S_K Phi_K ... S_1 Phi_1``. ``S f- = f+`` and ``S v = v`` for
``v`` in the surface. Where the field is continuous across the surface (``f+ = f-``, as with a
bilinear deadband, whose moment is continuous) ``S = I``: only the Jacobian jumps, and the flow is
``C^1`` across transversal crossings.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import ConvergenceError
from .piecewise import EventDrivenSimulator, PiecewiseOrbit

CONTINUITY_TOLERANCE = 1e-10  # relative jump of the field below which it is continuous (S = I)


def saltation_matrix(f_before: np.ndarray, f_after: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """``S = I + (f+ - f-) n^T / (n^T f-)``: ``I`` where the field is continuous (``|f+ - f-|`` at
    rounding level, grazing included); :class:`ConvergenceError` at a grazing (``n^T f- = 0``) of a
    discontinuous field."""
    f_before, f_after, normal = (np.asarray(v, dtype=float) for v in (f_before, f_after, normal))
    if np.linalg.norm(f_after - f_before) <= CONTINUITY_TOLERANCE * np.linalg.norm(f_before):
        return np.eye(f_before.size)
    rate = float(normal @ f_before)
    if rate == 0.0 or abs(rate) <= 1e-14 * np.linalg.norm(normal) * np.linalg.norm(f_before):
        raise ConvergenceError("saltation matrix at a grazing crossing: n^T f = 0")
    return np.eye(f_before.size) + np.outer(f_after - f_before, normal) / rate


def variational_flow(
    sim: EventDrivenSimulator, region: str, y0: np.ndarray, duration: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(y(duration), Phi)``: region ``region``'s flow from ``y0`` with its variational matrix,
    ``Phi' = f_y(y) Phi``, ``Phi(0) = I`` (no events: the segment is known to stay in the region)."""
    rhs, jac = sim.fields[region]
    n = y0.size

    def augmented(t, z):
        y, V = z[:n], z[n:].reshape(n, n)
        return np.concatenate([rhs(t, y), (jac(t, y) @ V).ravel()])

    z0 = np.concatenate([y0, np.eye(n).ravel()])
    sol = solve_ivp(augmented, (0.0, duration), z0, method=sim.method, rtol=sim.rtol, atol=sim.atol)
    if sol.status < 0:
        raise ConvergenceError(f"variational integration failed: {sol.message}")
    z = sol.y[:, -1]
    return z[:n], z[n:].reshape(n, n)


def segment_factors(sim: EventDrivenSimulator, orbit: PiecewiseOrbit) -> list[np.ndarray]:
    """``[Phi_1, S_1, Phi_2, S_2, ...]``: each segment's variational matrix and the saltation matrix
    of the crossing that ends it, in the order they act."""
    factors, y = [], np.asarray(orbit.state, dtype=float)
    regions = orbit.regions
    for k, (region, duration) in enumerate(zip(regions, orbit.durations, strict=True)):
        y, Phi = variational_flow(sim, region, y, float(duration))
        y = orbit.crossing_states[k]  # the located crossing, not the fixed-time end
        after = regions[(k + 1) % len(regions)]
        f_before, f_after = sim.fields[region][0](0.0, y), sim.fields[after][0](0.0, y)
        factors += [Phi, saltation_matrix(f_before, f_after, sim.model.normal(orbit.surfaces[k]))]
    return factors


def saltation_monodromy(sim: EventDrivenSimulator, orbit: PiecewiseOrbit) -> np.ndarray:
    """``M = S_K Phi_K ... S_1 Phi_1`` of ``orbit`` (from its start state, around once)."""
    M = np.eye(sim.model.n_states)
    for factor in segment_factors(sim, orbit):
        M = factor @ M
    return M


def finite_difference_monodromy(
    sim: EventDrivenSimulator, orbit: PiecewiseOrbit, relative_step: float = 1e-5
) -> tuple[np.ndarray, np.ndarray]:
    """``(y_s, dphi_T/dy at y_s)``: the monodromy matrix by central differences of the event-located
    time-``T`` map, at the state ``y_s`` half way through the first segment (step ``relative_step``
    times each state's size at the crossings and at ``y_s``). An independent check of
    :func:`saltation_monodromy` (conjugate to it: the same multipliers), sharing only the region fields.

    At a state on a switching surface the map is ``C^1`` but its second derivative jumps, and
    central differences lose an order (an error ``O(step)``); half way through a segment every
    crossing of the perturbed runs is transversal and interior, the map smooth, the error ``O(step^2)``.
    """
    region = orbit.regions[0]
    y0 = sim.flow(orbit.state, 0.5 * float(orbit.durations[0]), region)
    scale = np.maximum(np.abs(orbit.crossing_states).max(axis=0), np.abs(y0))
    scale = np.maximum(scale, 1e-6 * scale.max())
    columns = []
    for k in range(y0.size):
        step = relative_step * scale[k]
        plus, minus = y0.copy(), y0.copy()
        plus[k] += step
        minus[k] -= step
        images = [sim.flow(y, orbit.period, region) for y in (plus, minus)]
        columns.append((images[0] - images[1]) / (2 * step))
    return y0, np.column_stack(columns)
