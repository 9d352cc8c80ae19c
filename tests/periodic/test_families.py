"""Periodic orbits: collocation, Floquet multipliers, mesh adaptation, starts and continuation.

Reference values are independent of the code under test: closed forms (Stuart-Landau), tight
time integration (Van der Pol), and the established code's branch for the freeplay model.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from support import MODELS, REFERENCE_LCO

from flutter_casadi import Model
from flutter_casadi.core.branch import StopReason
from flutter_casadi.core.continuation import Mark, Settings, continue_branch
from flutter_casadi.model.library import load_model
from flutter_casadi.periodic import PeriodicProblem, product_eigenvalues
from flutter_casadi.periodic.collocation.floquet import transfer_matrices
from flutter_casadi.simulation.integrate import Section, simulate

REFERENCE = REFERENCE_LCO


def stuart_landau(b: float = 0.5, w: float = 3.0, k: float | None = None) -> Model:
    """``x' = b x - w z - x r^2``, ``z' = w x + b z - z r^2`` (and ``s' = -k s`` if ``k``).

    The cycle ``r = sqrt(b)`` has period ``2 pi / w`` and multipliers ``1``, ``exp(-2 b T)`` (and
    ``exp(-k T)``).
    """

    def rhs(y, p):
        x, z = y[0], y[1]
        r2 = x**2 + z**2
        out = [p["b"] * x - p["w"] * z - x * r2, p["w"] * x + p["b"] * z - z * r2]
        return out + ([-p["k"] * y[2]] if k is not None else [])

    params = {"b": b, "w": w, **({"k": k} if k is not None else {})}
    states = ["x", "z"] + (["s"] if k is not None else [])
    return Model(name="stuart-landau", states=states, params=params, rhs=rhs)


def circle_samples(radius: float, period: float, n_states: int, samples: int = 200):
    """A slightly wrong guess: the circle of ``radius`` over one ``period``."""
    t = np.linspace(0.0, period, samples)
    phase = 2 * np.pi * t / period
    y = np.zeros((samples, n_states))
    y[:, 0], y[:, 1] = radius * np.cos(phase), radius * np.sin(phase)
    return t, y


def rel(a, b) -> float:
    return float(abs(a - b) / abs(b))


# --- Floquet: the periodic Schur form on its own -------------------------------------------------
def test_product_eigenvalues_match_the_formed_product_on_random_sequences():
    rng = np.random.default_rng(0)
    for K, n in [(1, 3), (2, 1), (5, 4), (9, 6)]:
        factors = rng.standard_normal((K, n, n))
        product = np.linalg.multi_dot(factors[::-1]) if K > 1 else factors[0]
        expected = np.sort_complex(np.linalg.eigvals(product))
        got = np.sort_complex(product_eigenvalues(factors))
        assert np.max(np.abs(got - expected)) < 1e-12 * np.max(np.abs(expected))


def test_product_eigenvalues_resolve_two_hundred_decades():
    """Rotating, contracting pairs hidden by random orthogonal changes of basis: moduli 1 .. 1e-208."""
    rng = np.random.default_rng(1)
    n, K = 8, 400
    Z = [np.linalg.qr(rng.standard_normal((n, n)))[0] for _ in range(K)]
    Z.append(Z[0])
    factors, expected = [], []
    for j in range(0, n, 2):
        angle, decay = 0.05 * (j + 1), np.exp(-0.2 * j)
        expected += [decay**K * np.exp(1j * angle * K), decay**K * np.exp(-1j * angle * K)]
    for k in range(K):
        R = np.zeros((n, n))
        for j in range(0, n, 2):
            a, c = 0.05 * (j + 1), np.exp(-0.2 * j)
            R[j : j + 2, j : j + 2] = c * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        factors.append(Z[k + 1] @ R @ Z[k].T)
    got = product_eigenvalues(np.array(factors))
    for e in expected:
        assert np.min(np.abs(got - e)) < 1e-10 * abs(e)


# --- (1) Stuart-Landau: from the Hopf point, continued, and from samples ---------------------------
def test_stuart_landau_from_hopf_continued_to_a_user_point():
    b, w = 0.5, 3.0
    model = stuart_landau(0.0, w)
    problem = PeriodicProblem.from_hopf(model, {"b": 0.0}, "b", [0, 0], [1, -1j], w, 0.05, ntst=20)
    first = problem.start
    assert rel(first[problem.layout.period], 2 * np.pi / w) < 1e-10
    assert rel(problem.point(first).values["max_x"], np.sqrt(first[problem.parameter_index])) < 1e-8
    settings = Settings(ds=0.05, ds_max=0.2, max_steps=40)
    branch = continue_branch(
        problem, first, problem.start_direction, settings,
        bounds={problem.parameter_index: (-1.0, 1.0)}, marks=[Mark(problem.parameter_index, b)],
    )  # fmt: skip
    assert "bound" in branch.stop_reason
    uz = branch.special_of("UZ")[0]
    T = 2 * np.pi / w
    assert abs(uz.params["b"] - b) < 1e-12
    assert rel(uz.data["period"], T) < 1e-10
    assert rel(uz.data["max"]["x"], np.sqrt(b)) < 1e-8
    assert rel(uz.data["min"]["z"], -np.sqrt(b)) < 1e-8
    mu = uz.data["multipliers"]
    assert abs(mu[0] - 1) < 1e-10
    assert rel(mu[1], np.exp(-2 * b * T)) < 1e-8
    assert uz.data["stable"] and all(branch.stable == 1)
    for p in branch.points:  # the whole family: r = sqrt(b), T = 2 pi / w
        assert abs(p.values["max_x"] - np.sqrt(p.values["b"])) < 1e-8
        assert abs(p.values["period"] - T) < 1e-10
        assert p.info["trivial_multiplier_error"] < 1e-10


def test_stuart_landau_from_samples():
    b, w = 0.5, 3.0
    T = 2 * np.pi / w
    t, y = circle_samples(1.05 * np.sqrt(b), 1.01 * T, 2)
    problem = PeriodicProblem.from_orbit(stuart_landau(b, w), None, "b", t, y, ntst=20)
    point = problem.point(problem.start)
    assert rel(point.values["period"], T) < 1e-10
    assert rel(point.values["max_x"], np.sqrt(b)) < 1e-8
    assert rel(point.spectrum[1].real, np.exp(-2 * b * T)) < 1e-8 and point.stable


# --- (2) a strongly stiff cycle ------------------------------------------------------------------------
def test_stiff_cycle_multipliers_of_1e_38_and_1e_44():
    """b = 44, T = 1: radial multiplier exp(-88) = 6.05e-39 (coupled), decoupled exp(-100) = 3.7e-44."""
    b, w, k = 44.0, 2 * np.pi, 100.0
    t, y = circle_samples(1.01 * np.sqrt(b), 1.0, 3)
    problem = PeriodicProblem.from_orbit(stuart_landau(b, w, k), None, "b", t, y, ntst=100, adaptations=0)
    point = problem.point(problem.start)
    mu = point.spectrum
    assert abs(mu[0] - 1) < 1e-8 and point.info["trivial_multiplier_error"] < 1e-8
    assert rel(mu[1].real, np.exp(-88.0)) < 1e-5
    assert rel(mu[2].real, np.exp(-100.0)) < 1e-4
    assert np.all(mu.imag == 0) and point.stable
    # the formed monodromy matrix cannot see them: the periodic Schur form is what resolves them
    blocks = problem.system.jacobian_blocks(problem.start, problem.data())
    naive = np.linalg.eigvals(np.linalg.multi_dot(transfer_matrices(blocks, 3)[::-1]))
    assert np.min(np.abs(naive - np.exp(-88.0))) > 0.5 * np.exp(-88.0)


# --- (3) mesh adaptation on a relaxation oscillation -----------------------------------------------
def test_adapted_mesh_beats_the_uniform_one_on_van_der_pol():
    model = Model(
        name="van-der-pol", states=["x", "v"], params={"mu": 10.0},
        rhs=lambda y, p: [y[1], p["mu"] * (1 - y[0] ** 2) * y[1] - y[0]],
    )  # fmt: skip
    run = simulate(model, None, [2.0, 0.0], (0.0, 100.0), section=Section("v", 0.0, -1), method="DOP853",
                   rtol=1e-13, atol=1e-13)  # fmt: skip
    periods = np.diff(run.t_cross)
    T = periods[-1]
    assert abs(periods[-1] - periods[-2]) < 1e-9 and abs(T - 19.0784) < 1e-3  # the literature's value
    one = simulate(model, None, run.y_cross[-1], (0.0, T), t_eval=np.linspace(0.0, T, 2000),
                   method="DOP853", rtol=1e-10, atol=1e-12)  # fmt: skip
    errors = {}
    for adaptations in (0, 3):
        problem = PeriodicProblem.from_orbit(
            model, None, "mu", one.t, one.y, ntst=80, adaptations=adaptations
        )
        point = problem.point(problem.start)
        errors[adaptations] = abs(point.values["period"] - T)
        if adaptations:
            # the error estimate from the collocation defects, conservative by an order for the period
            assert point.info["mesh_error"] < 1e-5 and point.info["trivial_multiplier_error"] < 1e-6
    assert errors[3] < 1e-7 < errors[0]
    assert errors[3] < 1e-4 * errors[0]


# --- (5) the freeplay LCO against the reference branch ---------------------------------------------
def reference_at(k_theta: float) -> dict[str, float]:
    """The reference branch's stable LCO rows, cubic-interpolated at ``k_theta``.

    Only the part that is a graph over ``K_theta`` (between the vertical end at HB1 and the fold).
    """
    rows = [r for r in csv.DictReader(line for line in REFERENCE.open() if not line.startswith("#"))]
    rows = [r for r in rows if r["stable"] == "1" and 0.095 < float(r["K_theta"]) < 0.27]
    rows.sort(key=lambda r: float(r["K_theta"]))
    k = np.array([float(r["K_theta"]) for r in rows])
    return {
        name: float(CubicSpline(k, [float(r[name]) for r in rows])(k_theta))
        for name in ("period_s", "theta_max_deg", "theta_min_deg")
    }


@pytest.fixture(scope="module")
def freeplay_lco():
    model = load_model("basic-freeplay")
    params = {"K_theta": 0.15, "K_psi": 0.3}
    run = simulate(model, params, [np.deg2rad(0.17), 0, 0, 0], (0.0, 12.0),
                   section=Section("theta_dot", 0.0, -1), method="DOP853", rtol=1e-9, atol=1e-13)  # fmt: skip
    T = run.t_cross[-1] - run.t_cross[-2]
    one = simulate(model, params, run.y_cross[-1], (0.0, T), t_eval=np.linspace(0.0, T, 1001),
                   method="DOP853", rtol=1e-9, atol=1e-13)  # fmt: skip
    return PeriodicProblem.from_orbit(model, params, "K_theta", one.t, one.y, ntst=400)


def test_freeplay_lco_from_simulation_matches_the_reference(freeplay_lco):
    ref = reference_at(0.15)
    point = freeplay_lco.point(freeplay_lco.start)
    assert rel(point.values["period"], ref["period_s"]) < 1e-6
    assert abs(np.rad2deg(point.values["max_theta"]) - ref["theta_max_deg"]) < 1e-6
    assert abs(np.rad2deg(point.values["min_theta"]) - ref["theta_min_deg"]) < 1e-6
    assert point.stable
    assert point.info["trivial_multiplier_error"] < 1e-3 and point.info["mesh_error"] < 1e-8
    mesh = freeplay_lco.mesh
    assert mesh.ntst == 400 and np.min(mesh.widths) < 0.1 * np.max(mesh.widths)  # concentrated at the edges


@pytest.mark.slow
def test_freeplay_lco_continued_matches_the_reference_branch(freeplay_lco):
    problem = freeplay_lco
    marks = [Mark(problem.parameter_index, v) for v in (0.13, 0.20)]
    settings = Settings(ds=0.01, ds_max=0.02, max_steps=30)
    branch = continue_branch(problem, problem.start, settings=settings, marks=marks,
                             bounds={problem.parameter_index: (0.12, 0.21)})  # fmt: skip
    for uz in branch.special_of("UZ"):
        ref = reference_at(uz.params["K_theta"])
        assert rel(uz.data["period"], ref["period_s"]) < 1e-5
        assert uz.data["stable"]


# --- fold of cycles ---------------------------------------------------------------------------------
def test_fold_of_cycles_located_on_the_bautin_normal_form():
    """``r' = r (b + r^2 - r^4)``: cycles ``r^2 = (1 +- sqrt(1 + 4 b)) / 2`` meet at the LPC ``b = -1/4``."""

    def rhs(y, p):
        r2 = y[0] ** 2 + y[1] ** 2
        g = p["b"] + r2 - r2**2
        return [y[0] * g - p["w"] * y[1], y[1] * g + p["w"] * y[0]]

    model = Model(name="bautin", states=["x", "z"], params={"b": -0.1, "w": 2.0}, rhs=rhs)
    t, y = circle_samples(np.sqrt((1 - np.sqrt(0.6)) / 2), np.pi, 2)  # the small, unstable cycle
    problem = PeriodicProblem.from_orbit(model, None, "b", t, y, ntst=20)
    down = -np.eye(problem.layout.size)[problem.parameter_index]
    branch = continue_branch(problem, problem.start, down, Settings(ds=0.02, ds_max=0.05, max_steps=60),
                             bounds={problem.parameter_index: (-0.3, 0.5)})  # fmt: skip
    (lpc,) = branch.special_of("LPC")
    assert lpc.data["located"] and abs(lpc.params["b"] + 0.25) < 1e-10
    assert abs(lpc.data["max"]["x"] ** 2 - 0.5) < 1e-8
    assert rel(lpc.data["period"], np.pi) < 1e-10
    stable = branch.stable
    assert not stable[: lpc.index].any() and stable[lpc.index + 1 :].all()


# --- the --periodic entry point: families from every located HB ---------------------------------------
def test_periodic_branches_from_the_hopf_points_of_an_equilibrium_diagram():
    from flutter_casadi.studies.analyses import run_continuation

    model = load_model(str(MODELS / "normal_forms.py") + ":hopf")
    branches = run_continuation(model, "mu", -1.0, 1.0, periodic=True, marks=[0.5])
    (cycles,) = [b for b in branches if b.kind == "periodic"]
    assert cycles.parent == (0, 1) and "bound mu = 1" in cycles.stop_reason
    uz = cycles.special_of("UZ")[0]
    assert rel(uz.data["period"], np.pi) < 1e-10 and rel(uz.data["max"]["x"], np.sqrt(0.5)) < 1e-8
    assert rel(uz.data["multipliers"][1], np.exp(-2 * 0.5 * np.pi)) < 1e-8 and uz.data["stable"]


def test_family_from_one_hopf_point_to_another_ends_where_it_shrinks_back():
    """``r' = r (mu (1 - mu) - r^2)``, ``theta' = w``: Hopf points at mu = 0 and 1 joined by the cycles
    ``r^2 = mu (1 - mu)``. The family from mu = 0 ends as it shrinks onto the equilibrium at mu = 1
    (it would run on through that Hopf point along the same orbits, phase shifted), never past it,
    without the turn there as an LPC, and the Hopf point at mu = 1 starts no second family."""
    from flutter_casadi.studies.analyses import run_continuation

    def rhs(y, p):
        x, z = y[0], y[1]
        a = p["mu"] * (1 - p["mu"]) - (x**2 + z**2)
        return [a * x - p["w"] * z, p["w"] * x + a * z]

    model = Model(name="two-hopf", states=["x", "z"], params={"mu": -0.5, "w": 2.0}, rhs=rhs)
    branches = run_continuation(model, "mu", -0.5, 1.5, periodic=True, marks=[0.5])
    (cycles,) = [b for b in branches if b.kind == "periodic"]
    assert "shrank onto the equilibrium" in cycles.stop_reason
    mu = cycles.column("mu")
    assert np.all(np.diff(mu) > 0) and 1 - 2e-3 < mu[-1] <= 1 + 1e-9  # the orbit last before the HB
    assert cycles.special[-1].type == "EP" and cycles.special[-1].index == cycles.n_points - 1
    assert not cycles.special_of("LPC", "BPC")  # the turn at the Hopf point is no fold of cycles
    (uz,) = cycles.special_of("UZ")
    assert rel(uz.data["max"]["x"], 0.5) < 1e-8 and rel(uz.data["period"], np.pi) < 1e-10


@pytest.mark.slow
def test_freeplay_family_from_hb1_to_hb2_with_its_fold():
    """Figure 9's flutter branch: from HB1 (vertical start) over the LPC of the overhang back to HB2."""
    from flutter_casadi.equilibria.diagram import equilibrium_branches
    from flutter_casadi.periodic import periodic_branches

    model, params = load_model("basic-freeplay"), {"K_psi": 0.3}
    eq = equilibrium_branches(
        model, "K_theta", 0.05, 0.45, params=params, start=[0.002, 4e-4, 0, 0], mirror=False
    )
    settings = Settings(ds=1e-3, ds_max=5e-3, max_steps=300)
    (family,) = periodic_branches(
        model, eq[:1], "K_theta", 0.05, 0.45, params=params, marks=[0.15], settings=settings
    )
    assert "shrank onto the equilibrium" in family.stop_reason
    assert abs(family.points[-1].values["K_theta"] - 0.2761061302) < 1e-6
    (lpc,) = family.special_of("LPC")
    assert abs(lpc.params["K_theta"] - 0.280498) < 1e-5
    (uz,) = family.special_of("UZ")
    assert rel(uz.data["period"], reference_at(0.15)["period_s"]) < 2e-5 and uz.data["stable"]


# --- period doubling: branch switching to the doubled family ---------------------------------------
def rossler() -> Model:
    """Rossler's ``x' = -y - z``, ``y' = x + a y``, ``z' = b + z (x - c)``, ``a = b = 0.2``."""

    def rhs(y, p):
        x, v, z = y[0], y[1], y[2]
        return [-v - z, x + p["a"] * v, p["b"] + z * (x - p["c"])]

    return Model(name="rossler", states=["x", "y", "z"], params={"a": 0.2, "b": 0.2, "c": 2.5}, rhs=rhs)


def test_rossler_period_doubling_and_the_doubled_family():
    """The Rossler cycle (a = b = 0.2) doubles its period near c = 2.83 (the first step of its cascade,
    e.g. Strogatz, Nonlinear Dynamics and Chaos, sec. 12.3: period 2 between c = 2.5 and 3.5).
    Independent checks: the monodromy matrix from scipy's integration of the variational equation
    along the located PD orbit has a multiplier -1 (to 1e-5); the doubled family's period at c = 3
    is the return time of the stable period-2 attractor of a long simulation (every other crossing
    of the section x = 0), to 1e-6. The doubled family is the one branch switching at the PD gives."""
    from scipy.integrate import solve_ivp

    from flutter_casadi.periodic.families import continue_orbits, switched_families
    from flutter_casadi.periodic.switching import settled_orbit

    model = rossler()
    t, y = settled_orbit(model, {"c": 2.5}, [1.0, 1.0, 0.0], 300.0)
    primary = PeriodicProblem.from_orbit(model, {"c": 2.5}, "c", t, y, ntst=40)
    up = np.eye(primary.layout.size)[primary.parameter_index]
    settings = Settings(ds=0.02, ds_max=0.05, max_steps=100)
    branch = continue_orbits(primary, 2.4, 3.2, settings=settings, direction=up)
    (pd,) = [s for s in branch.special if s.type == "PD"]
    # located by its defining system: the reference value c = 2.832445 to its sixth digit
    assert pd.data["located"] and pd.params["c"] == pytest.approx(2.832445, abs=1e-6)

    a, b, c = 0.2, 0.2, pd.params["c"]

    def variational(_t, w):
        x, v, z = w[:3]
        J = np.array([[0, -1, -1], [1, a, 0], [z, 0, x - c]])
        return np.concatenate([[-v - z, x + a * v, b + z * (x - c)], (J @ w[3:].reshape(3, 3)).ravel()])

    w0 = np.concatenate([pd.u[:3], np.eye(3).ravel()])
    end = solve_ivp(variational, (0, pd.data["period"]), w0, rtol=1e-12, atol=1e-12, method="DOP853").y[:, -1]
    mu = np.linalg.eigvals(end[3:].reshape(3, 3))
    assert np.min(np.abs(mu + 1)) < 1e-5

    (family,) = switched_families([primary], [branch], 2.4, 3.2, marks=[3.0], settings=settings, limit=1)
    assert family.parent == (0, branch.special.index(pd))
    (uz,) = [s for s in family.special if s.type == "UZ"]
    assert uz.data["stable"] and uz.data["period"] == pytest.approx(2 * pd.data["period"], rel=0.01)
    run = simulate(
        model, {"c": 3.0}, [1.0, 1.0, 0.0], (0, 1500), section=Section("x", 0.0, 1), method="DOP853"
    )
    returns = run.t_cross[-1] - run.t_cross[-3], run.t_cross[-2] - run.t_cross[-4]
    assert returns == pytest.approx((uz.data["period"],) * 2, rel=1e-6)
    assert np.ptp(np.diff(run.t_cross[-6:])) > 1e-3  # period 2, not period 1 traversed twice


def test_a_simulated_family_labels_its_period_marks():
    """The van der Pol cycle (its period grows with mu: 6.663 at mu = 1) from a simulation at mu = 1:
    the period mark 6.8 is a UZ point of the family, located on it."""
    from flutter_casadi.periodic.families import simulated_family

    vdp = Model(
        name="vdp",
        states=["x", "v"],
        params={"mu": 1.0},
        rhs=lambda y, p: [y[1], p["mu"] * (1 - y[0] ** 2) * y[1] - y[0]],
    )
    start = {"state": [2.0, 0.0], "t_end": 40.0}
    branch, _ = simulated_family(vdp, "mu", 0.5, 1.5, {"mu": 1.0}, start, period_marks=[6.8])
    (uz,) = branch.special_of("UZ")
    assert uz.data["period"] == pytest.approx(6.8, abs=1e-10) and 1.0 < uz.params["mu"] < 1.5


def test_a_correction_onto_a_new_mesh_that_moves_the_period_far_is_not_taken():
    """``remesh`` corrects the orbit onto the new mesh, unless that moves ``T`` or the parameter by
    more than ``REMESH_SHIFT`` (1 %): Newton has then left for another solution, and the interpolated
    orbit is kept. A Stuart-Landau orbit with its period 0.2 % off is corrected; 5 % off, kept."""
    w = 3.0
    problem = PeriodicProblem.from_hopf(
        stuart_landau(0.0, w), {"b": 0.0}, "b", [0, 0], [1, -1j], w, 0.05, ntst=20
    )
    branch = continue_branch(problem, problem.start, problem.start_direction, Settings(ds=0.05, max_steps=5))
    u, tangent = problem.on_current(branch.points[-1]), np.zeros(problem.layout.size)
    tangent[problem.parameter_index] = 1.0  # the correction is on the plane b = const
    T = 2 * np.pi / w
    for off, corrected in ((1.002, True), (1.05, False)):
        bad = u.copy()
        bad[problem.layout.period] = off * T
        new, _ = problem.remesh(bad, tangent)
        expected = T if corrected else off * T
        assert rel(new[problem.layout.period], expected) < 1e-9, off


def test_a_family_leaving_a_state_bound_ends_on_it():
    """A family whose orbits leave ``|x| <= B`` ends on the bound, located (not at the last point
    inside it or the first past it): Stuart-Landau's cycles have radius ``sqrt(b)``, so the family
    from the Hopf point at b = 0 ends at ``b = B^2`` with ``max x = B``."""
    w, bound = 3.0, 0.5
    problem = PeriodicProblem.from_hopf(
        stuart_landau(0.0, w), {"b": 0.0}, "b", [0, 0], [1, -1j], w, 0.05, ntst=20
    )
    problem.state_bounds = {"x": bound}
    branch = continue_branch(problem, problem.start, problem.start_direction, Settings(ds=0.05))
    (stop,) = branch.stops
    assert stop.reason is StopReason.STATE_BOUND and "reached the bound |x| <= 0.5" in stop.message
    end = branch.points[-1]
    assert end.values["b"] == pytest.approx(bound**2, abs=1e-8)
    assert end.values["max_x"] == pytest.approx(bound, abs=1e-10)
    assert branch.special[-1].type == "EP" and branch.special[-1].params["b"] == end.values["b"]
