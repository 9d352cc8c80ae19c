"""Long-period orbits as homoclinic approximations (HOM), and the figure-12 problem end to end.

Reference: the Lorenz system ``x' = s (y - x)``, ``y' = x (r - z) - y``, ``z' = x y - b z`` at
``s = 10``, ``b = 8/3``. Its symmetric pair of unstable cycles is born at the subcritical Hopf points
of ``C+-`` at ``r_H = s (s + b + 3) / (s - b - 1) = 470/19 = 24.7368...`` (closed form) and grows, as
``r`` decreases, into the pair of homoclinic loops of the origin at the homoclinic explosion
``r_hom = 13.9265574`` (Sparrow, *The Lorenz Equations*, 1982: 13.926; Doedel, Krauskopf and Osinga,
Nonlinearity 19, 2006, to the digits given). The period grows without bound there while ``r``
converges: the family must end at HOM with ``r`` within 1e-3 of ``r_hom``.
"""

from __future__ import annotations

import numpy as np
import pytest
from support import PROBLEMS, R_HOM, hopf_start, lorenz

from flutter_casadi import Model
from flutter_casadi.core.continuation import Settings
from flutter_casadi.periodic import PeriodicProblem
from flutter_casadi.periodic.families import continue_orbits
from flutter_casadi.periodic.problem import HOM_TOL


def test_lorenz_family_ends_at_the_homoclinic_explosion():
    model = lorenz()
    problem = hopf_start(model)
    branch = continue_orbits(problem, 5.0, 30.0, settings=Settings(ds=0.05, ds_max=1.0, max_steps=400))
    *_, hom, end = branch.special
    assert hom.type == "HOM" and end.type == "EP" and "period blow-up" in branch.stop_reason
    assert hom.params["r"] == pytest.approx(R_HOM, abs=1e-3)
    t0 = branch.points[0].values["period"]
    assert hom.data["period"] > 10 * t0 and hom.data["stable"] is False
    assert set(hom.data) >= {"period", "max", "min", "stable", "multipliers"}
    r = branch.column("r")
    # r decreases monotonically from the Hopf point to HOM (to its rounding on the converged tail)
    assert np.all(np.diff(r) < 1e-8)


def test_fixed_period_continuation_follows_the_homoclinic_curve():
    """The HOM orbit at b = 8/3 followed at a long period in (r, b), its estimated error within the
    families' HOM tolerance at every point, passes b = 2.4 where the one-parameter family at b = 2.4
    blows up (its own HOM), to 1e-6: both approximate the same curve to their tolerances."""
    from flutter_casadi.core.continuation import Mark, continue_branch
    from flutter_casadi.periodic.homoclinic import FixedPeriodProblem

    model = lorenz()
    settings = Settings(ds=0.05, ds_max=1.0, max_steps=400)
    problem = hopf_start(model)
    branch = continue_orbits(problem, 5.0, 30.0, settings=settings)
    hom = branch.points[branch.special[-2].index]
    fixed = FixedPeriodProblem.from_orbit_point(problem, hom, "b")
    assert np.max(np.abs(fixed.G(fixed.start))) < 1e-8
    direction = np.zeros(fixed.n_unknowns)
    direction[fixed.layout.period] = -1.0  # b decreasing
    curve = continue_branch(
        fixed, fixed.start, direction, Settings(ds=0.01, ds_max=0.05, max_steps=60),
        bounds={fixed.layout.period: (2.3, 3.0)}, marks=[Mark(fixed.layout.period, 2.4)],
    )  # fmt: skip
    (uz,) = [s for s in curve.special if s.type == "UZ"]
    assert uz.data["period"] >= hom.values["period"]  # kept, or doubled where the error needed it
    assert np.all(curve.arrays()["homoclinic_error"] <= HOM_TOL * (1 + curve.column("r")))

    assert uz.params["r"] == pytest.approx(_lorenz_hom_at(2.4), abs=1e-6)


def _lorenz_hom_at(b: float, mesh_tol: float | None = None) -> float:
    """``r`` of the HOM point ending the Lorenz family of the Hopf point of ``C+`` at ``b``."""
    model = lorenz()
    other = Model(name="lorenz", states=model.states, params={**model.params, "b": b}, rhs=model.rhs)
    s = 10.0
    r = s * (s + b + 3) / (s - b - 1)
    c = np.sqrt(b * (r - 1))
    J = np.array([[-s, s, 0], [1, -1, -c], [c, c, -b]])
    lam, vec = np.linalg.eig(J)
    k = int(np.argmax(lam.imag))
    start = PeriodicProblem.from_hopf(
        other, {"r": r}, "r", np.array([c, c, r - 1]), vec[:, k], lam[k].imag, 1e-2, 60
    )
    start.mesh_tol = mesh_tol
    family = continue_orbits(start, 2.0, 40.0, settings=Settings(ds=0.05, ds_max=1.0, max_steps=400))
    assert family.special[-2].type == "HOM"
    return family.special[-2].params["r"]


def test_user_points_of_a_homoclinic_curve_are_graded_after_a_doubling():
    """Down to b = 0.2 the Lorenz homoclinic curve doubles its period twice (near b = 0.7 and 0.32);
    a UZ point located in a step across a doubling starts from the chord between orbits of two
    periods (it once converged to r = 9.68 at b = 0.4). Each is corrected again on a mesh graded to
    it: at b = 0.4 and 0.7 on the HOM of the one-parameter family at that b to 1e-7, on a mesh
    meeting mesh_tol, within the HOM tolerance by its own estimate."""
    from flutter_casadi.core.curves import CurvePlane
    from flutter_casadi.periodic.homoclinic import FixedPeriodProblem, homoclinic_curve

    problem = hopf_start(lorenz())
    problem.mesh_tol = 1e-6
    branch = continue_orbits(problem, 5.0, 30.0, settings=Settings(ds=0.05, ds_max=1.0, max_steps=400))
    fixed = FixedPeriodProblem.from_orbit_point(problem, branch.points[branch.special[-2].index], "b")
    plane = CurvePlane(["r", "b"], [(1.0, 60.0), (0.2, 3.0)], marks=[0.4, 0.7])
    curve = homoclinic_curve(fixed, plane)
    assert len(fixed.lengthened) >= 3  # (the start's doubling and two on the way down)
    uz = {round(sp.params["b"], 12): curve.points[sp.index] for sp in curve.special if sp.type == "UZ"}
    assert sorted(uz) == [0.4, 0.7]
    for b, point in uz.items():
        assert point.values["r"] == pytest.approx(_lorenz_hom_at(b, 1e-6), abs=1e-7), b
        assert point.info["mesh_error"] <= 1e-6
        assert point.info["homoclinic_error"] <= HOM_TOL * (1 + point.values["r"])


def test_a_homoclinic_curve_passes_a_turning_point_of_its_second_parameter():
    """The Lorenz homoclinic curve in (r, c) with ``b = c - 0.1 (r - r*)^2`` (``r*`` the HOM point at
    b = 8/3) turns in c near r = 12.6 (c 2.48): there the drift in r at a fixed c has no bound, the
    distance to the companion along the curve's normal stays small. The curve passes the turn to the
    range's bounds both ways, within the HOM tolerance at every point, and crosses c = 2.55 twice, each
    time on the HOM of the one-parameter family at the corresponding b to 1e-6."""
    from flutter_casadi.core.branch import StopReason
    from flutter_casadi.core.curves import CurvePlane
    from flutter_casadi.periodic.collocation.mesh import Mesh
    from flutter_casadi.periodic.homoclinic import FixedPeriodProblem, homoclinic_curve

    problem = hopf_start(lorenz())
    branch = continue_orbits(problem, 5.0, 30.0, settings=Settings(ds=0.05, ds_max=1.0, max_steps=400))
    hom = branch.points[branch.special[-2].index]
    r_star, lorenz_rhs = hom.values["r"], lorenz().rhs

    def rhs(y, p):
        return lorenz_rhs(y, {**p, "b": p["c"] - 0.1 * (p["r"] - r_star) ** 2})

    bent = Model(
        name="lorenz-bent", states=["x", "y", "z"], params={"s": 10.0, "r": r_star, "c": 8 / 3}, rhs=rhs
    )
    mesh = Mesh(hom.info["mesh"], hom.info["ncol"])
    fixed = FixedPeriodProblem(bent, ("r", "c"), {"r": r_star, "c": 8 / 3}, mesh, hom.u)
    curve = homoclinic_curve(fixed, CurvePlane(["r", "c"], [(11.0, 16.0), (2.3, 3.5)], marks=[2.55]))
    assert [stop.reason for stop in curve.stops] == [StopReason.RANGE_END] * 2, curve.stop_reason
    c = curve.column("c")
    assert c.min() < 2.49 and c[0] > 2.55 and c[-1] > 2.55  # (it turned)
    assert np.all(curve.arrays()["homoclinic_error"] <= HOM_TOL * (1 + curve.column("r")))
    uz = [curve.points[sp.index].values for sp in curve.special if sp.type == "UZ"]
    assert len(uz) == 2
    for values in uz:
        b = values["c"] - 0.1 * (values["r"] - r_star) ** 2
        assert values["r"] == pytest.approx(_lorenz_hom_at(b), abs=1e-6), b


@pytest.mark.parametrize(("period", "mesh_tol"), [(2.0, None), (4.0, 1e-6)])
def test_a_short_orbit_is_lengthened_to_the_homoclinic_tolerance(period, mesh_tol):
    """An orbit of the Lorenz family far from its homoclinic explosion (r off r_hom by 0.26 at period
    2, by 7e-4 at period 4), the start of a homoclinic curve, has its period doubled until the
    estimated error meets the HOM tolerance; its r is then the published r_hom to 5e-8 (its digits).
    On a fixed mesh, or on meshes adapted to ``mesh_tol`` (the family's orbits, and the one started
    from, on meshes of other NTST than the last)."""
    from flutter_casadi.periodic.homoclinic import FixedPeriodProblem

    problem = hopf_start(lorenz())
    problem.mesh_tol = mesh_tol
    branch = continue_orbits(problem, 5.0, 30.0, settings=Settings(ds=0.05, ds_max=1.0, max_steps=400))
    k = int(np.argmin(np.abs(branch.column("period") - period)))
    assert abs(branch.points[k].values["r"] - R_HOM) > 5e-4
    fixed = FixedPeriodProblem.from_orbit_point(problem, branch.points[k], "b")
    u = fixed.meeting_tolerance(fixed.start)
    assert fixed.period_value > 2 * period and fixed.lengthened
    assert fixed.distance_to_homoclinic(u) <= HOM_TOL * (1 + R_HOM)
    assert np.max(np.abs(fixed.G(u))) < 1e-8 and u[fixed.layout.period] == pytest.approx(8 / 3)
    assert u[fixed.layout.parameter] == pytest.approx(R_HOM, abs=5e-8)


def test_bogdanov_takens_homoclinic_curve_is_the_published_parabola():
    """The Bogdanov-Takens normal form ``x' = y, y' = b1 + b2 x + x^2 - x y``: its Hopf family at b2 =
    -0.5 ends at HOM, and the homoclinic curve followed from there with default options (b2 < 0, a
    second parameter of either sign) is ``b1 = -(6/25) b2^2 + O(b2^3)`` (Kuznetsov, *Elements of
    Applied Bifurcation Theory*, section 8.4): ``b1 / b2^2`` at b2 = -0.05 and -0.025, extrapolated
    to b2 = 0 (Richardson, the error linear in b2), is -6/25 to 1e-4."""
    from flutter_casadi.core.curves import CurvePlane
    from flutter_casadi.periodic.homoclinic import FixedPeriodProblem, homoclinic_curve

    def rhs(y, p):
        return [y[1], p["b1"] + p["b2"] * y[0] + y[0] ** 2 - y[0] * y[1]]

    model = Model(name="bogdanov-takens", states=["x", "y"], params={"b1": 0.0, "b2": -0.5}, rhs=rhs)
    lam, vec = np.linalg.eig(np.array([[0.0, 1.0], [-0.5, 0.0]]))  # at the Hopf point b1 = 0, x = 0
    k = int(np.argmax(lam.imag))
    start = PeriodicProblem.from_hopf(model, {"b1": 0.0}, "b1", np.zeros(2), vec[:, k], lam[k].imag, 1e-3, 40)
    family = continue_orbits(start, -1.0, 1.0)
    assert family.special[-2].type == "HOM"
    fixed = FixedPeriodProblem.from_orbit_point(start, family.points[family.special[-2].index], "b2")
    curve = homoclinic_curve(
        fixed, CurvePlane(["b1", "b2"], [(-1.0, 1.0), (-0.5, -0.02)], marks=[-0.05, -0.025])
    )
    ratio = {
        round(sp.params["b2"], 12): sp.params["b1"] / sp.params["b2"] ** 2
        for sp in curve.special
        if sp.type == "UZ"
    }
    assert 2 * ratio[-0.025] - ratio[-0.05] == pytest.approx(-6 / 25, abs=1e-4)


def test_a_companion_that_cannot_be_moved_is_made_anew():
    """Where the companion orbit cannot be moved to the next point (here: never), the orbit of half
    the period on the point's normal line is followed down its family from the point instead: the
    estimate stays finite, within the HOM tolerance at a curve start that met it, and the new
    companion solves its collocation system at exactly half the period."""
    from flutter_casadi.periodic.homoclinic import FixedPeriodProblem

    problem = hopf_start(lorenz())
    problem.mesh_tol = 1e-6
    branch = continue_orbits(problem, 5.0, 30.0, settings=Settings(ds=0.05, ds_max=1.0, max_steps=400))
    fixed = FixedPeriodProblem.from_orbit_point(problem, branch.points[branch.special[-2].index], "b")
    u = fixed.meeting_tolerance(fixed.start)
    fixed._move_companion = lambda here: False
    error = fixed.distance_to_homoclinic(u)
    assert np.isfinite(error) and error <= HOM_TOL * (1 + R_HOM)
    family, orbit = fixed.companion
    assert orbit[family.layout.period] == pytest.approx(0.5 * fixed.period_value, rel=1e-12)
    assert np.max(np.abs(family.G(orbit))) < 1e-8


def test_a_tolerance_no_period_can_meet_ends_the_curve_with_that_reason():
    """With a tolerance below what any period within 64 times the first meets, the curve of the Lorenz
    HOM orbit stops at its start, both ways, on the reason ``tolerance``, not after points it cannot
    vouch for."""
    from flutter_casadi.core.branch import StopReason
    from flutter_casadi.core.curves import CurvePlane
    from flutter_casadi.periodic.homoclinic import LONGEST, FixedPeriodProblem, homoclinic_curve

    problem = hopf_start(lorenz())
    problem.mesh_tol = 1e-6  # (each doubling moves the orbit onto a mesh of another size)
    branch = continue_orbits(problem, 5.0, 30.0, settings=Settings(ds=0.05, ds_max=1.0, max_steps=400))
    hom = branch.points[branch.special[-2].index]
    fixed = FixedPeriodProblem.from_orbit_point(problem, hom, "b", hom_tol=1e-30)
    curve = homoclinic_curve(fixed, CurvePlane(["r", "b"], [(5.0, 30.0), (2.5, 2.8)]))
    assert [stop.reason for stop in curve.stops] == [StopReason.TOLERANCE] * 2, curve.stop_reason
    assert "above the tolerance" in curve.stop_reason and curve.n_points <= 3
    assert hom.values["period"] < curve.column("period").max() <= LONGEST * hom.values["period"]


def test_periodic_start_key_is_checked(tmp_path):

    from flutter_casadi.errors import InputError
    from flutter_casadi.studies.problem_file import load_problem_file

    problems = PROBLEMS
    (start,) = load_problem_file(problems / "fig12.toml").analysis("equilibria").options["periodic_start"]
    assert start["t_end"] == 15.0 and len(start["state"]) == 4 and start["bounds"] == {"theta": 0.0175}
    text = (problems / "fig12.toml").read_text().replace("t_end = 15.0, ", "")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(InputError, match="periodic_start"):
        load_problem_file(bad)


def _fig12_checks(summary: dict, tol: float) -> None:
    periodic = [b for b in summary["branches"] if b["kind"] == "periodic"]
    hom = [s for b in periodic for s in b["special_points"] if s["type"] == "HOM"]
    assert len(hom) >= 2  # the Hopf family and the bowtie family both end at the homoclinic orbit
    for s in hom:
        assert s["params"]["K_theta"] == pytest.approx(0.366, abs=tol)
    lpc = sorted(s["params"]["K_theta"] for b in periodic for s in b["special_points"] if s["type"] == "LPC")
    for lo, hi in [(0.31, 0.34), (0.39, 0.42), (0.60, 0.63)]:  # the bowtie's folds: about 0.32, 0.41, 0.62
        assert any(lo < k < hi for k in lpc), (lo, hi, lpc)


@pytest.mark.slow
def test_fig12_end_to_end(tmp_path):
    import json

    from flutter_casadi.studies.run import run_problem

    path = PROBLEMS / "fig12.toml"
    run_problem(path, tmp_path / "out")
    _fig12_checks(json.loads((tmp_path / "out" / "summary.json").read_text()), 2e-3)


def test_the_fixed_period_problem_is_assembled_numerically_as_its_symbolic_residual():
    """The numeric ``G`` and bordered ``G_u`` of a fixed-period orbit (the periodic kernels, the period's
    column replaced by the second parameter's) against the symbolic residual and CasADi's Jacobian of
    it; the bordered matrix is solved by condensation as a dense factorisation solves it."""
    from flutter_casadi.core.evaluation import Evaluator
    from flutter_casadi.core.sparse import with_row
    from flutter_casadi.periodic.collocation.mesh import Mesh
    from flutter_casadi.periodic.homoclinic import FixedPeriodProblem

    model = lorenz()
    mesh = Mesh.uniform(7, 4)
    rng = np.random.default_rng(2)
    profile = np.cos(2 * np.pi * mesh.nodes[:, None] * np.arange(1, 4)[None, :]) + 0.1 * rng.standard_normal(
        (mesh.n_nodes, 3)
    )
    orbit = np.concatenate([profile.ravel(), [1.3, 20.0]])
    fixed = FixedPeriodProblem(model, ("r", "b"), {"r": 20.0, "b": 8 / 3}, mesh, orbit)
    u = fixed.start + 1e-2 * rng.standard_normal(fixed.n_unknowns)
    data = fixed.data()
    G, J = Evaluator(fixed.residual)(u, data)[0], Evaluator(fixed.jacobian)(u, data)[0]
    np.testing.assert_allclose(fixed.G(u), np.asarray(G).ravel(), rtol=1e-12, atol=1e-12)
    row = rng.standard_normal(fixed.n_unknowns)
    bordered = fixed.bordered_jacobian(u, row)
    expected = with_row(J, row).toarray()
    np.testing.assert_allclose(bordered.toarray(), expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fixed.G_u(u).toarray(), expected[:-1], rtol=1e-12, atol=1e-12)
    b = rng.standard_normal(fixed.n_unknowns)
    np.testing.assert_allclose(bordered.structured_lu({}).solve(b), np.linalg.solve(expected, b), rtol=1e-8)
