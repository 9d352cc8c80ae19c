"""The continuation engine: clean stops, kept points, step control, user points, determinant signs."""

import casadi as ca
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from flutter_casadi import Model
from flutter_casadi.core.branch import Stop, StopReason
from flutter_casadi.core.continuation import Mark, Settings, continue_branch
from flutter_casadi.core.sparse import determinant_sign, factorize
from flutter_casadi.equilibria.problem import EquilibriumProblem


def circle_problem():
    """x' = x^2 + mu^2 - 1 (plus a stable y): the unit circle in (mu, x), folds at mu = +-1."""
    return EquilibriumProblem(
        Model("circle", ["x", "y"], {"mu": 0.0}, lambda y, p: [y[0] ** 2 + p["mu"] ** 2 - 1, -y[1]]), "mu", {}
    )


def test_follows_a_closed_curve_through_two_folds():
    problem = circle_problem()
    branch = continue_branch(
        problem, np.array([1.0, 0.0, 0.0]), settings=Settings(ds=0.05, ds_max=0.1, max_steps=90)
    )
    mu, x = branch.column("mu"), branch.column("x")
    assert np.allclose(mu**2 + x**2, 1, atol=1e-10)
    folds = branch.special_of("LP")
    assert len(folds) >= 2
    assert all(abs(abs(s.params["mu"]) - 1) < 1e-10 for s in folds)
    steps = np.diff([p.arclength for p in branch.points])
    assert steps.max() <= 0.1 + 1e-12  # ds_max holds


def test_closed_curve_stops_when_it_returns_to_its_start():
    problem = circle_problem()
    branch = continue_branch(problem, np.array([1.0, 0.0, 0.0]), settings=Settings(ds=0.05, ds_max=0.1))
    assert branch.stop_reason.startswith("closed loop")
    assert 2 * np.pi - 0.1 <= branch.points[-1].arclength <= 2 * np.pi + 0.1
    assert len(branch.special_of("LP")) == 2


def test_a_closed_curve_traced_both_ways_is_run_once():
    """The backward half closes the loop; the forward half would run it again and is not traced."""
    problem = circle_problem()
    once = continue_branch(problem, np.array([1.0, 0.0, 0.0]), settings=Settings(ds=0.05, ds_max=0.1))
    both = continue_branch(
        problem, np.array([1.0, 0.0, 0.0]), settings=Settings(ds=0.05, ds_max=0.1), both_ways=True
    )
    assert [s.reason for s in both.stops] == [StopReason.CLOSED_LOOP, StopReason.CLOSED_LOOP]
    assert both.n_points == once.n_points
    assert abs(np.ptp([p.arclength for p in both.points]) - 2 * np.pi) < 0.1
    assert len(both.special_of("LP")) == 2


def test_user_points_are_exact():
    problem = circle_problem()
    marks = [Mark(problem.parameter_index, 0.5), Mark(problem.parameter_index, -0.25)]
    branch = continue_branch(
        problem, np.array([1.0, 0.0, 0.0]), settings=Settings(max_steps=400), marks=marks
    )
    uz = branch.special_of("UZ")
    assert {round(s.params["mu"], 14) for s in uz} == {0.5, -0.25}
    for s in uz:
        assert abs(s.state[0] ** 2 + s.params["mu"] ** 2 - 1) < 1e-12


def test_corrector_failure_stops_cleanly_and_keeps_points():
    """x = sqrt(mu) has no real continuation past mu = 0: the branch stops there, saying why."""
    model = Model("sqrt", ["x"], {"mu": 1.0}, lambda y, p: [y[0] - ca.sqrt(p["mu"])])
    problem = EquilibriumProblem(model, "mu", {})
    branch = continue_branch(problem, np.array([1.0, 1.0]), direction=np.array([0.0, -1.0]))
    assert "corrector failed" in branch.stop_reason and "mu" in branch.stop_reason
    mu = branch.column("mu")
    assert mu.min() < 1e-3 and np.all(mu >= 0)
    assert np.allclose(branch.column("x"), np.sqrt(mu), atol=1e-9)
    assert branch.special[-1].type == "EP"


def test_interrupt_keeps_every_point():
    problem = circle_problem()
    calls = {"n": 0}
    point = problem.point

    def interrupting(u):
        calls["n"] += 1
        if calls["n"] > 10:
            raise KeyboardInterrupt
        return point(u)

    problem.point = interrupting
    branch = continue_branch(problem, np.array([1.0, 0.0, 0.0]))
    assert branch.interrupted and branch.stops[-1].reason is StopReason.INTERRUPTED
    assert branch.n_points >= 9
    assert np.allclose(branch.column("mu") ** 2 + branch.column("x") ** 2, 1, atol=1e-10)


def test_user_points_on_the_bounds_are_labelled():
    """A mark at a range end is the end point itself (both labels)."""
    problem = circle_problem()
    marks = [Mark(problem.parameter_index, 0.5)]
    branch = continue_branch(problem, np.array([1.0, 0.0, 0.0]), bounds={2: (-0.5, 0.5)}, marks=marks)
    (uz,) = branch.special_of("UZ")
    assert uz.params["mu"] == 0.5 and branch.special[-1].type == "EP"
    assert abs(uz.state[0] ** 2 + 0.25 - 1) < 1e-12


def test_a_problem_stop_hook_ends_the_branch_before_the_point():
    """``stop_reason(u)`` ends the branch at the first corrected point it objects to (x < 0 here)."""
    problem = circle_problem()
    problem.end_of_branch = lambda u: Stop(StopReason.STATE_BOUND, "x became negative") if u[0] < 0 else None
    branch = continue_branch(problem, np.array([1.0, 0.0, 0.0]), settings=Settings(ds=0.05, ds_max=0.1))
    assert branch.stop_reason.startswith("stopped at mu = ") and branch.stop_reason.endswith(
        "x became negative"
    )
    x = branch.column("x")
    assert np.all(x >= 0) and x[-1] < 0.1  # every point kept up to the stop, none past it
    assert branch.special[-1].type == "EP" and branch.special[-1].index == branch.n_points - 1


def test_an_inadmissible_correction_is_rejected_not_accepted():
    """``inadmissible(u)`` rejects a converged correction (x < 0 here): the step is halved until the
    branch ends on ``ds_min``, naming the hook's reason; no point past it is kept."""
    problem = circle_problem()
    problem.inadmissible = lambda u: "x is negative" if u[0] < 0 else None
    branch = continue_branch(problem, np.array([1.0, 0.0, 0.0]), settings=Settings(ds=0.05, ds_max=0.1))
    assert "corrector left the branch: x is negative" in branch.stop_reason
    assert np.all(branch.column("x") >= 0) and branch.column("x").min() < 1e-3  # reached x = 0, not past


@settings(max_examples=40, deadline=None)
@given(n=st.integers(61, 160), seed=st.integers(0, 10_000))
def test_determinant_sign_from_the_sparse_lu_equals_numpys(n, seed):
    """``sign det A`` from SuperLU's factors and the parities of its row and column permutations
    (the BP test, and the tangent's factorisation that supplies it) against numpy's ``slogdet``."""
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.05, random_state=seed) + sp.diags(rng.standard_normal(n))
    expected = np.linalg.slogdet(A.toarray())[0]
    _, sign = factorize(A, with_sign=True)
    assert determinant_sign(A) == expected == sign


def test_a_corrector_that_jumps_far_from_the_predictor_is_rejected():
    """``x' = x^3 - x - mu`` from the fold at ``x = 1/sqrt(3)``, predicted along ``mu``: Newton in ``x``
    starts where ``G_x = 0`` and lands on the far root (``x`` about -1.15), 170 steps away; the
    corrector rejects it (the step is then halved), unless ``max_correction`` allows it."""
    from flutter_casadi.core.continuation import _correct, _State
    from flutter_casadi.errors import ConvergenceError

    model = Model("cubic", ["x"], {"mu": 0.0}, lambda y, p: [y[0] ** 3 - y[0] - p["mu"]])
    problem = EquilibriumProblem(model, "mu", {})
    x0 = 1 / np.sqrt(3) - 1e-3
    state = _State(u=np.array([x0, x0**3 - x0]), t=np.array([0.0, 1.0]), s=0.0)
    w = np.ones(2)
    with pytest.raises(ConvergenceError, match="jumped"):
        _correct(problem, state, 0.01, w, Settings(corrector="newton", newton_max_iter=12))
    far, _ = _correct(
        problem, state, 0.01, w, Settings(corrector="newton", newton_max_iter=12, max_correction=np.inf)
    )
    assert far[0] < -1.0 and abs(far[0] ** 3 - far[0] - far[1]) < 1e-10


def test_events_of_one_step_are_placed_where_they_were_located():
    """Two special points detected in one step go onto the branch in the order of their located points
    along the chord, not of their tests' interpolations (which can disagree: a torus point just before
    a sharp fold of cycles); a point on another discretisation keeps its test's fraction."""
    from flutter_casadi.core.continuation import _along

    problem = circle_problem()
    ua, ub = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    located = ua + 0.8 * (ub - ua) + np.array([0.1, 0.0, 0.1])  # off the chord, projected at 0.8 + 0
    assert _along(problem, located, ua, ub, 0.1) == pytest.approx(0.8)
    assert _along(problem, np.zeros(5), ua, ub, 0.1) == 0.1
