"""Starts of orbit families other than the Hopf point: a settled simulation, a period doubling and a
branch point of cycles.

:func:`settled_orbit` cuts one period out of a time simulation (for
:meth:`PeriodicProblem.from_orbit`); :func:`period_doubled` switches to the period-doubled family
at a located PD point, along the Floquet eigenfunction of the multiplier -1; :func:`crossing_family`
to the family that crosses a branch at a located BPC, along the second kernel vector of ``G_u``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..core.branch import Branch, SpecialPoint
from ..core.switching import branch_point_directions
from ..errors import ConvergenceError, InputError
from ..model.ode import Model
from .collocation.mesh import Mesh
from .defining_systems import floquet_eigenfunction
from .problem import PeriodicProblem


def settled_orbit(
    model: Model,
    params: Mapping[str, float] | None,
    state: Sequence[float],
    t_end: float,
    samples: int = 40001,
) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)``: one period of the orbit a time simulation from ``state`` has settled on by ``t_end``.

    The period is the time back from ``t_end`` to the latest earlier close return to the final
    state (distance below 2 % of the orbit's size over the last half of the run); raises
    :class:`ConvergenceError` if there is none (the run settled on an equilibrium, or not at all).
    The run is CVODES's BDF (compiled; 0.9 s for figure 12's start, where scipy's Radau took 28 s): the
    orbit is a first guess that collocation then corrects.
    """
    from ..simulation.integrate import simulate

    times = np.linspace(0.0, t_end, samples)
    run = simulate(model, params, state, (0.0, t_end), times, method="cvodes-bdf", rtol=1e-8, atol=1e-11)
    t, y = run.t[samples // 2 :], run.y[samples // 2 :]
    size = np.ptp(y, axis=0)
    if np.max(size) < 1e-12:
        raise ConvergenceError(f"the simulation from {list(state)} settled on an equilibrium")
    d = np.linalg.norm((y - y[-1]) / np.maximum(size, 1e-6 * np.max(size)), axis=1)
    inner = np.flatnonzero((d[1:-1] < d[:-2]) & (d[1:-1] <= d[2:]) & (d[1:-1] < 0.02)) + 1
    far = np.flatnonzero(d > 0.2)
    inner = inner[inner < far[-1]] if far.size else inner[:0]
    if not inner.size:
        raise ConvergenceError(
            f"the simulation from {list(state)} did not settle on an orbit by t = {t_end:g}"
        )
    k = inner[-1]
    return t[k:] - t[k], y[k:]


def pd_eigenvector(problem: PeriodicProblem, u: np.ndarray) -> np.ndarray:
    """The Floquet eigenvector of multiplier -1 along the orbit ``u`` (at a PD point), as a profile.

    ``v' = T f_y(y(tau)) v`` with ``v(1) = -v(0)`` (:func:`floquet_eigenfunction`), returned as an
    ``(N m + 1, n)`` profile with ``int |v|^2 dtau = 1``.
    """
    lay = problem.layout
    v = floquet_eigenfunction(problem.G_u(u), lay.n_states, lay.ncol, lay.ntst, -1.0).real
    v = v.reshape(lay.n_nodes, lay.n_states)
    w = problem.weights()[lay.profile].reshape(lay.n_nodes, lay.n_states)
    return v / np.sqrt(np.sum(w * v * v))


def period_doubled(
    problem: PeriodicProblem, u: np.ndarray, amplitude: float = 1e-2, adapt_every: int | None = None
) -> PeriodicProblem:
    """The period-doubled family at a located PD point ``u`` of ``problem`` (branch switching).

    The orbit traversed twice (period ``2 T``, mesh of ``2 NTST`` intervals) plus ``amplitude``
    times the PD eigenvector ``v`` continued antiperiodically (``v`` on the first half, ``-v`` on
    the second: :func:`pd_eigenvector`), corrected with its projection on that direction held fixed
    (as :meth:`PeriodicProblem.from_hopf` does at a Hopf point). ``start_direction`` is the
    eigenvector direction: the doubled family leaves the primary (traversed twice) along it.
    """
    lay, mesh = problem.layout, problem.mesh
    profile = lay.profile_of(u)
    v = pd_eigenvector(problem, u)
    doubled = Mesh(np.concatenate([mesh.points / 2, 0.5 + mesh.points[1:] / 2]), mesh.ncol)
    y2 = np.concatenate([profile[:-1], profile])
    v2 = np.concatenate([v[:-1], -v])
    scale = amplitude * max(np.max(np.ptp(profile, axis=0)), 1e-12)
    T, lam = float(u[lay.period]), float(u[lay.parameter])
    param = problem.parameters[0]
    params = {**problem.params, param: problem.natural(u)}
    guess = np.concatenate([(y2 + scale * v2).ravel(), [2 * T, lam]])
    new = PeriodicProblem(
        problem.model,
        param,
        params,
        doubled,
        guess,
        problem.adapt_every if adapt_every is None else adapt_every,
        problem.scale,
    )
    new.mesh_tol, new.period_marks = problem.mesh_tol, problem.period_marks
    direction = np.concatenate([v2.ravel(), [0.0, 0.0]])
    new.start = new.correct(guess, new.weights() * direction, "period-doubled orbit")
    new.reference = new.layout.profile_of(new.start).copy()
    new.start_direction = direction
    return new


def crossing_family(problem: PeriodicProblem, branch: Branch, bpc: SpecialPoint) -> PeriodicProblem:
    """The family of cycles that crosses ``branch`` (computed with ``problem``) at its located BPC.

    At a branch point of cycles the kernel of ``G_u`` is two-dimensional: the branch's tangent
    (here the chord through the neighbouring points) and the crossing family's, the kernel vector
    W-orthogonal to it (:func:`~flutter_casadi.core.switching.branch_point_directions`). The new
    problem starts at the BPC orbit on its mesh with that vector as ``start_direction``; continue it
    with ``continue_orbits(new, lo, hi, exact_tangent=True)`` (the direction *is* the first tangent:
    ``G_u`` is singular at the start), and with ``-start_direction`` for the other half.
    """
    if bpc.type != "BPC" or not bpc.data.get("located") or bpc.u is None:
        raise InputError("crossing_family needs a located branch point of cycles (BPC) of the branch")
    point = branch.points[bpc.index]
    mesh = Mesh(point.info["mesh"], point.info["ncol"])
    param = problem.parameters[0]
    params = {**problem.params, param: bpc.params[param]}
    new = PeriodicProblem(problem.model, param, params, mesh, bpc.u, problem.adapt_every, problem.scale)
    new.mesh_tol, new.period_marks = problem.mesh_tol, problem.period_marks
    neighbours = (max(bpc.index - 1, 0), min(bpc.index + 1, branch.n_points - 1))
    before, after = (branch.points[k] for k in neighbours)
    chord = new.on_current(after) - new.on_current(before)
    new.start_direction = branch_point_directions(new, bpc.u, chord)
    return new
