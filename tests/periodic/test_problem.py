"""PeriodicProblem's own bookkeeping: the collocation systems it keeps as its mesh changes size."""

from __future__ import annotations

import gc
import weakref

import numpy as np

from flutter_casadi import Model
from flutter_casadi.periodic import PeriodicProblem
from flutter_casadi.periodic import problem as periodic_problem
from flutter_casadi.periodic.collocation.mesh import Mesh, on_ladder


def _circle_problem(ntst: int) -> PeriodicProblem:
    """The cycle ``r = 1`` of ``x' = x - z - x r^2``, ``z' = x + z - z r^2`` on a uniform mesh."""
    model = Model("circle", ["x", "z"], {"b": 1.0},
                  lambda y, p: [p["b"] * y[0] - y[1] - y[0] * (y[0] ** 2 + y[1] ** 2),
                                y[0] + p["b"] * y[1] - y[1] * (y[0] ** 2 + y[1] ** 2)])  # fmt: skip
    mesh = Mesh.uniform(ntst)
    angle = 2 * np.pi * mesh.nodes
    u = np.concatenate([np.column_stack([np.cos(angle), np.sin(angle)]).ravel(), [2 * np.pi, 1.0]])
    return PeriodicProblem(model, "b", None, mesh, u)


def test_systems_of_past_mesh_sizes_are_released():
    """Remeshing through many sizes (adaptations, refinements for special points) keeps the systems of
    the last ``MESH_SYSTEMS_KEPT`` sizes alone, each with its patterns; a size met again within them
    is reused, and the problem still evaluates on its current mesh."""
    problem = _circle_problem(20)
    sizes = [on_ladder(n) for n in range(20, 200, 15)]
    systems = []
    for ntst in sizes:
        problem.mesh = Mesh.uniform(ntst)
        problem.system.numeric  # noqa: B018  (the assembly, with the patterns of its size)
        systems.append(weakref.ref(problem.system))
    gc.collect()
    alive = [ref() for ref in systems if ref() is not None]
    assert len(alive) <= periodic_problem.MESH_SYSTEMS_KEPT
    current, previous = problem.system, alive[-2] if len(alive) > 1 else None
    problem.mesh = Mesh.uniform(sizes[-2])
    assert previous is None or problem.system is previous
    problem.mesh = Mesh.uniform(sizes[-1])
    assert problem.system is current
    u = problem.layout.pack(np.zeros((problem.layout.n_nodes, 2)), 2 * np.pi, 1.0)
    problem.reference = problem.layout.profile_of(u).copy()  # the phase reference on this mesh
    assert problem.G(u).shape == (problem.layout.size - 1,)
