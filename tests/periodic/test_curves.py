"""Two-parameter curves of folds of cycles (LPC) against the closed form of the Bautin normal form.

``r' = r (mu + beta r^2 - r^4)``, ``theta' = omega``: cycles ``r^2 = (beta +- sqrt(beta^2 + 4 mu)) / 2``
meet at the fold ``mu = -beta^2 / 4``, ``r^2 = beta / 2`` (``beta > 0``), period ``2 pi / omega``; the
curve ends at the generalised-Hopf point ``mu = beta = 0`` where the cycles shrink to the origin.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from flutter_casadi import CurvePlane, Model
from flutter_casadi.core.continuation import Settings, continue_branch
from flutter_casadi.periodic import Mesh, PeriodicProblem
from flutter_casadi.periodic.curves import CycleBifurcationCurve, cycle_bifurcation_curve

OMEGA = 2.0


def bautin() -> Model:
    def rhs(y, p):
        r2 = y[0] ** 2 + y[1] ** 2
        g = p["mu"] + p["beta"] * r2 - r2**2
        return [y[0] * g - OMEGA * y[1], y[1] * g + OMEGA * y[0]]

    return Model(name="bautin", states=["x", "z"], params={"mu": -0.05, "beta": 0.5}, rhs=rhs)


@pytest.fixture(scope="module")
def lpc_branch():
    """The small (unstable) cycle at mu = -0.05, beta = 0.5, continued down in mu through its LPC."""
    model = bautin()
    r = np.sqrt((0.5 - np.sqrt(0.25 - 0.2)) / 2)
    t = np.linspace(0.0, np.pi, 200)
    y = np.c_[r * np.cos(OMEGA * t), r * np.sin(OMEGA * t)]
    problem = PeriodicProblem.from_orbit(model, None, "mu", t, y, ntst=20)
    down = -np.eye(problem.layout.size)[problem.parameter_index]
    settings = Settings(ds=0.01, ds_max=0.03, max_steps=60)
    branch = continue_branch(
        problem, problem.start, down, settings, bounds={problem.parameter_index: (-0.2, 0.1)}
    )
    (lpc,) = branch.special_of("LPC")
    assert lpc.data["located"] and abs(lpc.params["mu"] + 0.0625) < 1e-10
    return model, branch, lpc


def check_closed_form(curve, tol=1e-8):
    mu, beta = curve.column("mu"), curve.column("beta")
    assert np.max(np.abs(mu + beta**2 / 4)) < tol
    for s in ("x", "z"):
        assert np.max(np.abs(curve.column(f"max_{s}") ** 2 - beta / 2)) < tol
        assert np.max(np.abs(curve.column(f"min_{s}") ** 2 - beta / 2)) < tol
    assert np.max(np.abs(curve.column("period") - 2 * np.pi / OMEGA)) < tol
    assert max(p.info["critical_multiplier_error"] for p in curve.points) < 1e-6  # 1 is a double multiplier


def test_lpc_curve_of_the_bautin_normal_form_ends_at_the_generalised_hopf_point(lpc_branch):
    model, branch, lpc = lpc_branch
    curve = cycle_bifurcation_curve(model, branch, lpc, CurvePlane(["mu", "beta"], [(-1.0, 0.1), (0.0, 1.0)]))
    assert curve.kind == "LPC" and curve.parameters == ["mu", "beta"]
    check_closed_form(curve)
    beta = curve.column("beta")
    assert beta.min() < 1e-3 and beta.max() == pytest.approx(1.0, abs=1e-12)  # GH end .. the range end
    assert "generalised-Hopf" in curve.stop_reason and "reached the bound beta = 1" in curve.stop_reason
    (gh,) = curve.special_of("GH")
    assert gh.index == 0 and abs(gh.params["mu"]) < 1e-8 and abs(gh.params["beta"]) < 1e-8
    assert [s.index for s in curve.special_of("EP")] == [0, curve.n_points - 1]


def test_lpc_curve_with_remeshing_and_a_log_scale(lpc_branch):
    model, branch, lpc = lpc_branch
    plane = CurvePlane(["mu", "beta"], [(-1.0, 0.1), (0.05, 1.0)], scales=("linear", "log"))
    curve = cycle_bifurcation_curve(model, branch, lpc, plane, adapt_every=2)
    check_closed_form(curve)
    beta = curve.column("beta")
    assert beta.min() == pytest.approx(0.05, rel=1e-12) and beta.max() == pytest.approx(1.0, rel=1e-12)
    assert not curve.special_of("GH")
    assert len({tuple(p.info["mesh"]) for p in curve.points}) > 1  # the mesh moved


def test_lpc_curve_meshes_meet_the_tolerance_given(lpc_branch):
    """Each adaptation chooses the NTST whose estimated orbit error meets ``mesh_tol``: a tighter
    tolerance, more intervals, and the error below it along the whole curve."""
    model, branch, lpc = lpc_branch
    plane = CurvePlane(["mu", "beta"], [(-1.0, 0.1), (0.3, 0.9)])
    sizes = {}
    for tol in (1e-4, 1e-9):
        curve = cycle_bifurcation_curve(model, branch, lpc, plane, adapt_every=2, mesh_tol=tol)
        check_closed_form(curve)
        errors = [p.info["mesh_error"] for p in curve.points]  # the start's: the branch's (NTST 20)
        assert np.median(errors) < tol and np.mean(np.array(errors) < tol) > 0.8
        sizes[tol] = max(len(p.info["mesh"]) for p in curve.points)
    assert sizes[1e-9] > sizes[1e-4]


def test_an_adapted_mesh_brings_the_tangent_of_its_own_jacobian(lpc_branch):
    """The tangent handed back with the point moved onto an adapted mesh spans the kernel of the
    Jacobian there (the interpolated one does not), oriented along the one it replaces."""
    from flutter_casadi.core.continuation import tangent_at

    model, branch, lpc = lpc_branch
    start = branch.points[lpc.index]
    mesh = Mesh(start.info["mesh"], start.info["ncol"])
    problem = CycleBifurcationCurve(
        model, "LPC", ["mu", "beta"], lpc.params, ("linear", "linear"), mesh, lpc.u, 1, mesh_tol=1e-9
    )
    t0 = tangent_at(problem, problem.u0, np.eye(problem.n_unknowns)[problem.parameter_index + 1])
    old = problem.mesh
    u, t = problem.accept(problem.u0, t0)
    interpolated = problem._onto_mesh(t0, old)  # onto the new mesh
    assert problem.mesh.ntst != old.ntst  # moved onto another mesh, of another size
    J = problem.G_u(u)
    assert np.linalg.norm(J @ t) < 1e-9 * np.linalg.norm(t)
    assert np.linalg.norm(J @ interpolated) > 1e3 * np.linalg.norm(J @ t)
    assert np.sum(problem.weights() * t * interpolated) > 0


def test_block_jacobian_equals_casadi_jacobian(lpc_branch):
    model, branch, lpc = lpc_branch
    start = branch.points[lpc.index]
    mesh = Mesh(start.info["mesh"], start.info["ncol"])
    problem = CycleBifurcationCurve(model, "LPC", ["mu", "beta"], lpc.params, ("linear", "log"), mesh, lpc.u)
    u = problem.u0 + 1e-3 * np.random.default_rng(1).standard_normal(problem.n_unknowns)
    x, d = ca.SX.sym("u", problem.n_unknowns), ca.DM(problem.data())
    full = ca.Function("J", [x], [ca.jacobian(problem.residual(x, d), x)])
    assert np.max(np.abs(problem.G_u(u).toarray() - np.array(full(u)))) < 1e-12


def test_lpc_curve_passes_a_cusp_of_cycles_and_labels_it():
    """Two fold-of-cycles curves of ``r' = r (mu + beta r^2 + 1.5 r^4 - r^6)`` meet at a cusp at
    ``(1/8, -3/4)``: the curve from the fold at beta = -0.6 passes it onto the other, labelled CP."""
    from support import MODELS

    from flutter_casadi.model.library import load_model
    from flutter_casadi.studies.analyses import run_continuation, run_curves

    model = load_model(f"{MODELS / 'normal_forms.py'}:cusp_of_cycles")
    branches = run_continuation(model, "mu", -0.1, 0.4, {"mu": -0.05, "beta": -0.6}, periodic=True)
    folds = sorted(sp.params["mu"] for b in branches for sp in b.special if sp.type == "LPC")
    r2 = [0.5 + 0.05**0.5, 0.5 - 0.05**0.5]  # mu'(r^2) = 0: the two folds at beta = -0.6
    assert folds == pytest.approx([r * (r * r - 1.5 * r + 0.6) for r in r2], abs=1e-6)
    (curve,) = run_curves(model, branches, ["LPC"], CurvePlane(["mu", "beta"], [(-0.1, 0.4), (-1.0, -0.3)]))
    (cusp,) = curve.special_of("CP")
    assert cusp.params["mu"] == pytest.approx(0.125, abs=1e-4)
    assert cusp.params["beta"] == pytest.approx(-0.75, abs=1e-4)
    assert [s.reason.value for s in curve.stops] == ["range_end", "range_end"]


def test_a_pair_of_cp_labels_a_step_or_two_apart_is_dropped_as_a_zigzag():
    """Two CP labels within ZIGZAG_STEPS points are the corrector's zigzag: dropped with a note; a
    CP on its own (a cusp of cycles, after which the curve runs back along itself) stays; of three
    in a run (the curve reversed once), the middle one stays as the cusp."""
    from flutter_casadi.core.branch import Branch, SpecialPoint
    from flutter_casadi.periodic.curves import ZIGZAG_STEPS, _drop_zigzags

    def label(kind: str, index: int) -> SpecialPoint:
        return SpecialPoint(kind, index, {"K_theta": 0.5 + index / 100, "K_psi": 0.2}, np.zeros(2))

    curve = Branch(kind="LPC", parameters=["K_theta", "K_psi"], params={}, state_names=["x", "y"])
    curve.special = [label("EP", 0), label("CP", 10), label("CP", 10 + ZIGZAG_STEPS), label("CP", 40)]
    curve.special += [label("EP", 60)]
    _drop_zigzags(curve)
    assert [(s.type, s.index) for s in curve.special] == [("EP", 0), ("CP", 40), ("EP", 60)]
    (note,) = curve.notes
    assert "K_theta = 0.6" in note and "K_theta = 0.63" in note and "zigzag" in note
    curve.notes = []
    curve.special = [label("EP", 0), *(label("CP", 10 + k * ZIGZAG_STEPS) for k in range(3)), label("EP", 60)]
    _drop_zigzags(curve)
    assert [(s.type, s.index) for s in curve.special] == [("EP", 0), ("CP", 10 + ZIGZAG_STEPS), ("EP", 60)]
    (note,) = curve.notes
    assert note.startswith("3 CP labels") and f"one kept, at point {10 + ZIGZAG_STEPS}" in note
