"""Segmented (hybrid) periodic orbits of the true-deadband basic model: the collocated orbit against
event-driven simulation, a finer mesh and the closed forms of the linear outer region; the figure 9
flutter branch with its fold and grazing points; the family past a grazing."""

import numpy as np
import pytest
from support import deadband_lco

from flutter_casadi.core.continuation import Settings, arclength_system
from flutter_casadi.core.newton import newton
from flutter_casadi.equilibria.piecewise_affine import piecewise_equilibria
from flutter_casadi.periodic.segmented import Signature
from flutter_casadi.periodic.segmented_families import (
    continue_segmented,
    problem_from_orbit,
    signature_after_grazing,
    switch_at_grazing,
)
from flutter_casadi.simulation.piecewise import EventDrivenSimulator, periodic_orbit
from flutter_casadi.simulation.saltation import finite_difference_monodromy, saltation_monodromy

PARAMS = {"K_psi": 0.3, "K_theta": 0.15}
HB1, HB2 = 0.0922022521, 0.2761061302  # the linear model's Hopf points (spec): the outer region's
OMEGA2 = 26.996889  # rad/s at HB2
LPC_SMOOTH = 0.2804980401  # the established code's fold at e/d = 1e-4 (reference CSV)


@pytest.fixture(scope="module")
def start_and_model():
    model, sim, orbit = deadband_lco()
    return (sim, orbit), model


@pytest.fixture(scope="module")
def start(start_and_model):
    return start_and_model[0]


@pytest.fixture(scope="module")
def model(start_and_model):
    return start_and_model[1]


def solved(problem):
    row = np.zeros(problem.n_unknowns)
    row[problem.parameter_index] = 1.0
    return newton(arclength_system(problem, row, problem.u0), problem.u0, 1e-12, 1e-12).x


def compare_with_simulation(model, problem, u):
    """Period, theta extremes and multipliers of the collocated orbit and of the simulated one
    through the same start state (Newton on the Poincare map of the upper surface)."""
    point = problem.point(u)
    params = problem.parameter_values(u)
    sim = EventDrivenSimulator(model, params)
    orbit = periodic_orbit(
        model,
        params,
        problem.profile(u, 0)[0],
        surface="upper",
        direction=-1,
        extremes=["theta"],
        simulator=sim,
    )
    lo, hi = orbit.extremes["theta"]
    mu = np.sort_complex(np.linalg.eigvals(saltation_monodromy(sim, orbit)))
    _, F = finite_difference_monodromy(sim, orbit)
    return {
        "period": abs(point.values["period"] - orbit.period) / orbit.period,
        "amplitude": max(abs(point.values["min_theta"] - lo), abs(point.values["max_theta"] - hi)) / hi,
        "multipliers": np.max(np.abs(np.sort_complex(point.spectrum) - mu)),
        "finite_differences": np.max(np.abs(np.sort_complex(np.linalg.eigvals(F)) - mu)),
        "stable": point.stable,
    }


def test_collocated_orbit_matches_simulation_and_a_finer_mesh(model, start):
    sim, orbit = start
    problem = problem_from_orbit(sim, orbit, "K_theta", intervals=20)
    assert problem.signature == Signature(("inside", "above"), ("upper", "upper"))
    u = solved(problem)
    errors = compare_with_simulation(model, problem, u)
    assert errors["period"] < 1e-9 and errors["amplitude"] < 1e-8
    assert errors["multipliers"] < 1e-7 and errors["finite_differences"] < 1e-7 and errors["stable"]
    fine = problem_from_orbit(sim, orbit, "K_theta", intervals=40)
    period = fine.point(solved(fine)).values["period"]
    assert problem.point(u).values["period"] == pytest.approx(period, rel=1e-10)
    assert np.abs(problem.point(u).spectrum).min() > 0  # the four multipliers, none lost


def test_signature_after_grazing():
    two = Signature(("inside", "above"), ("upper", "upper"))
    assert signature_after_grazing(two, 0) == Signature(("above",), (None,))
    four = Signature(("inside", "above", "inside", "below"), ("upper", "upper", "lower", "lower"))
    assert signature_after_grazing(four, 1) == Signature(("inside", "below"), ("lower", "lower"))


@pytest.fixture(scope="module")
def flutter_branch(start):
    sim, orbit = start
    problem = problem_from_orbit(sim, orbit, "K_theta", intervals=20)
    return problem, continue_segmented(problem, settings=Settings(ds=0.005, ds_max=0.02, max_steps=400))


def test_figure9_branch_ends_at_grazings_at_the_linear_hopf_values(model, flutter_branch):
    """Outside the deadband the field is linear: the orbit grazes the corner where the orbit of
    the linear centre at a Hopf value touches theta = d, with the Hopf period 2 pi / omega."""
    _, branch = flutter_branch
    grazings = [s for s in branch.special if s.type == "GR"]
    assert len(grazings) == 2 and all(g.data["located"] for g in grazings)
    (low, high) = sorted(grazings, key=lambda g: g.params["K_theta"])
    assert low.params["K_theta"] == pytest.approx(HB1, abs=2e-10)
    assert high.params["K_theta"] == pytest.approx(HB2, abs=2e-10)
    assert high.data["period"] == pytest.approx(2 * np.pi / OMEGA2, rel=1e-7)
    for g in grazings:
        assert g.data["min"]["theta"] == pytest.approx(model.params["delta"], rel=1e-10)
        assert g.data["durations"][0] == pytest.approx(0.0, abs=1e-12)
    assert [s.type for s in branch.special].count("EP") == 2
    assert all(stop.reason == "special_point" for stop in branch.stops)


def test_figure9_branch_fold_and_stability(flutter_branch):
    _, branch = flutter_branch
    (fold,) = [s for s in branch.special if s.type == "LPC"]
    assert fold.data["located"]
    assert fold.params["K_theta"] == pytest.approx(LPC_SMOOTH, abs=1e-6)  # the smooth model's, to O(e/d)
    k = fold.index
    K = np.array([p.values["K_theta"] for p in branch.points])
    assert K[k] == pytest.approx(K.max(), abs=1e-12)
    stable = np.array([p.stable for p in branch.points])
    assert stable[:k].all() and not stable[k + 1 : -1].any()  # stable below the fold, unstable past it
    # (the grazing orbit at the end is the linear centre at HB2: its pair of multipliers is at 1)


def test_figure9_branch_matches_simulation_along_it(model, flutter_branch):
    """The issue's check: period and amplitude to 1e-6, multipliers to 1e-4 (stable and unstable)."""
    problem, branch = flutter_branch
    picks = np.linspace(2, branch.n_points - 3, 4).astype(int)
    for i in picks:
        errors = compare_with_simulation(model, problem, branch.points[i].u)
        assert errors["period"] < 1e-6 and errors["amplitude"] < 1e-6, i
        assert errors["multipliers"] < 1e-4 and errors["finite_differences"] < 1e-4, i
        assert errors["stable"] == branch.points[i].stable


def test_past_the_grazing_the_linear_centre_collapses_onto_the_equilibrium(model, flutter_branch):
    problem, branch = flutter_branch
    high = max((s for s in branch.special if s.type == "GR"), key=lambda g: g.params["K_theta"])
    new = switch_at_grazing(problem, high, EventDrivenSimulator(model, high.params))
    assert new.signature == Signature(("above",), (None,))
    vertical = continue_segmented(new, settings=Settings(ds=0.005, ds_max=0.05, max_steps=200))
    K = np.array([p.values["K_theta"] for p in vertical.points])
    assert np.allclose(K, HB2, atol=2e-10)  # a vertical family: the linear centre at HB2
    assert "collapsed" in [stop.reason for stop in vertical.stops]
    (above,) = [e for e in piecewise_equilibria(model, {"K_psi": 0.3, "K_theta": HB2}) if e.region == "above"]
    end = vertical.points[-1] if vertical.stops[-1].reason == "collapsed" else vertical.points[0]
    assert end.values["min_theta"] < above.state[0] < end.values["max_theta"]
    assert end.values["max_theta"] - end.values["min_theta"] < 0.1 * (
        high.data["max"]["theta"] - high.data["min"]["theta"]
    )
