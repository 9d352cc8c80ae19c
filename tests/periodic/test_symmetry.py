"""The mirror image of a family of periodic orbits (Z2 symmetry) against the family computed anew."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_casadi import Model
from flutter_casadi.core.continuation import Settings
from flutter_casadi.equilibria.diagram import equilibrium_branches
from flutter_casadi.periodic import PeriodicProblem, periodic_branches
from flutter_casadi.periodic.collocation.mesh import Mesh
from flutter_casadi.periodic.families import continue_orbits
from flutter_casadi.periodic.symmetry import MirrorError, breaks_symmetry, mirror_family


def two_wells() -> Model:
    """``x' = v``, ``v' = x - x^3 + (mu - x^2) v + c x^2``: odd for ``c = 0``; its equilibria
    ``(+-1, 0)`` have a Hopf point at ``mu = 1`` (``omega = sqrt 2``), whose families end at the
    homoclinic orbit of the saddle at the origin."""

    def rhs(y, p):
        x, v = y[0], y[1]
        return [v, x - x**3 + (p["mu"] - x**2) * v + p["c"] * x**2]

    return Model(name="two-wells", states=["x", "v"], params={"mu": 0.5, "c": 0.0}, rhs=rhs)


def test_the_mirrored_family_is_the_family_computed_from_the_mirrored_hopf_point():
    model = two_wells()
    eq = equilibrium_branches(model, "mu", 0.0, 2.0, start=[1, 0])
    assert len(eq) == 2 and [s.type for s in eq[1].special] == ["EP", "HB", "EP"]
    both = periodic_branches(model, eq, "mu", 0.0, 2.0, marks=[0.9])
    (computed,) = periodic_branches(model, eq[1:], "mu", 0.0, 2.0, marks=[0.9])
    image = both[1]
    assert "mirror image" in image.notes[-1] and not any("mirror image" in n for n in computed.notes)
    assert image.parent == (eq[1].id, 1) and image.counters["corrector_calls"] == 0
    for kind in ("UZ", "HOM"):
        (a,), (b,) = image.special_of(kind), computed.special_of(kind)
        assert abs(a.params["mu"] - b.params["mu"]) < 1e-8
        assert abs(a.data["period"] / b.data["period"] - 1) < (1e-10 if kind == "UZ" else 1e-4)
        for m in ("max", "min"):
            assert np.allclose(list(a.data[m].values()), list(b.data[m].values()), atol=1e-7)
    (uz,) = image.special_of("UZ")
    (orig,) = both[0].special_of("UZ")
    assert uz.data["max"]["x"] == -orig.data["min"]["x"] and np.array_equal(uz.state, -orig.state)


def test_a_mirror_image_that_is_no_orbit_is_refused():
    model = two_wells()
    (eq,) = equilibrium_branches(model, "mu", 0.0, 2.0, start=[1, 0], mirror=False)
    (hb,) = eq.special_of("HB")
    problem = PeriodicProblem.from_hopf(
        model, hb.params, "mu", hb.state, hb.data["eigenvector"], hb.data["omega"], 1e-2
    )
    family = continue_orbits(problem, 0.0, 2.0, settings=Settings(max_steps=4))
    image = mirror_family(family, problem)
    assert np.allclose(image.column("min_x"), -family.column("max_x"), rtol=0, atol=0)
    problem.params["c"] = 0.1  # the same orbits, now of a model that is not odd
    with pytest.raises(MirrorError, match="is not an orbit"):
        mirror_family(family, problem)


def test_a_symmetry_breaking_direction_is_told_from_a_symmetric_one():
    """``S y(tau) = -y(tau + 1/2)``: the circle is S-invariant; S reverses the even harmonics of a
    direction (the crossing family of a symmetry-breaking pitchfork) and keeps the odd ones."""
    mesh = Mesh.uniform(40, 4)
    tau = mesh.nodes

    def vector(profile, tail=(0.0, 0.0)):
        return np.concatenate([np.ravel(profile), tail])

    circle = vector(np.column_stack([np.cos(2 * np.pi * tau), np.sin(2 * np.pi * tau)]), (6.0, 0.3))
    even = vector(np.column_stack([np.ones_like(tau), np.cos(4 * np.pi * tau)]))
    odd = vector(np.column_stack([np.cos(2 * np.pi * tau), np.zeros_like(tau)]))
    assert breaks_symmetry(mesh, circle, even, 2)
    assert not breaks_symmetry(mesh, circle, odd, 2)
    assert not breaks_symmetry(mesh, circle, even + vector(np.zeros((tau.size, 2)), (0.1, 0.0)), 2)  # T moves
    lopsided = circle + 0.2 * even  # an orbit with an even harmonic is not its own image
    assert not breaks_symmetry(mesh, lopsided, even, 2)
