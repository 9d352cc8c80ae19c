"""Period doubling, torus and branch points of cycles against closed forms.

Each model is a Stuart-Landau oscillator ``x' = mu x - w z - x r^2``, ``z' = w x + mu z - z r^2``
(the cycle ``r^2 = mu``, period ``2 pi / w``, multipliers 1 and ``exp(-2 mu T)``) driving a planar
subsystem ``zeta = (p, s)`` that vanishes on the cycle. Its linearisation there is constant in a frame
that turns with the oscillator's phase ``phi``, so its multipliers are known exactly:

    torus:   zeta' = (nu - a r^2) zeta + om2 J zeta                      exp((nu - a mu) T +- i om2 T)
    flip:    zeta turning at half the phase, rates (nu - a r^2, -1)     -exp((nu - a mu) T), -exp(-T)
    pitchfork of cycles: the same at the full phase, with ``-alpha^3``  exp((nu - a mu) T), exp(-T)

(``alpha`` the component of ``zeta`` along ``(cos phi, sin phi)``, which the cubic saturates: the
cycles ``alpha = +-sqrt(nu - a mu)`` branch off). So NS, PD and BPC lie at ``nu = a mu``, the NS
angle is ``theta = om2 T`` and with ``w = w0 + mu`` it sweeps the strong resonances along the curve.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from flutter_casadi import CurvePlane, Model
from flutter_casadi.core.continuation import Settings
from flutter_casadi.periodic import PeriodicProblem, continue_orbits, crossing_family
from flutter_casadi.periodic.curves import cycle_bifurcation_curve
from flutter_casadi.periodic.defining_systems import CycleBifurcationSystem

A, W0, OM2, W = 0.5, 1.5, 1.0, 2.0
OM3 = 0.7  # the fold-torus model's torus rate: angle 2 pi OM3 / W = 0.7 pi, no strong resonance
CURVE_STEPS = Settings(ds=0.05, ds_max=0.25, corrector="newton")


def _oscillator(y, p, w):
    x, z = y[0], y[1]
    r2 = x**2 + z**2
    return [p["mu"] * x - w * z - x * r2, w * x + p["mu"] * z - z * r2], r2


def _turning(y, p, r2, half: bool):
    """The subsystem of rates ``(nu - a r^2, -1)`` in the frame turning with ``phi / 2`` or ``phi``."""
    x, z, ps, ss = y[0], y[1], y[2], y[3]
    r = ca.sqrt(r2)
    c, s = (x / r, z / r) if half else ((x**2 - z**2) / r2, 2 * x * z / r2)  # cos, sin of twice the frame
    rate1, rate2 = p["nu"] - A * r2, -1.0
    mean, half_gap = (rate1 + rate2) / 2, (rate1 - rate2) / 2
    spin = W / 2 if half else W
    return [
        -spin * ss + mean * ps + half_gap * (c * ps + s * ss),
        spin * ps + mean * ss + half_gap * (s * ps - c * ss),
    ]


def torus_model() -> Model:
    def rhs(y, p):
        osc, r2 = _oscillator(y, p, W0 + p["mu"])
        rate = p["nu"] - A * r2
        return osc + [rate * y[2] - OM2 * y[3], OM2 * y[2] + rate * y[3]]

    return Model(name="torus", states=["x", "z", "p", "s"], params={"mu": 1.0, "nu": 0.3}, rhs=rhs)


def flip_model() -> Model:
    def rhs(y, p):
        osc, r2 = _oscillator(y, p, W)
        return osc + _turning(y, p, r2, half=True)

    return Model(name="flip", states=["x", "z", "p", "s"], params={"mu": 1.0, "nu": 0.2}, rhs=rhs)


def pitchfork_model() -> Model:
    def rhs(y, p):
        osc, r2 = _oscillator(y, p, W)
        lin = _turning(y, p, r2, half=False)
        alpha3 = ((y[0] * y[2] + y[1] * y[3]) / ca.sqrt(r2)) ** 3
        return osc + [lin[0] - alpha3 * y[0] / ca.sqrt(r2), lin[1] - alpha3 * y[1] / ca.sqrt(r2)]

    return Model(name="pitchfork", states=["x", "z", "p", "s"], params={"mu": 1.0, "nu": 0.2}, rhs=rhs)


def primary(model: Model, w: float, ntst: int = 20, hi: float = 0.8):
    """``(problem, branch)``: the cycle ``r = 1`` (``mu = 1``, ``zeta = 0``) continued in ``nu`` to ``hi``."""
    t = np.linspace(0.0, 2 * np.pi / w, 100)
    y = np.c_[np.cos(w * t), np.sin(w * t), 0 * t, 0 * t]
    problem = PeriodicProblem.from_orbit(model, None, "nu", t, y, ntst=ntst, adaptations=0)
    up = np.eye(problem.layout.size)[problem.parameter_index]
    settings = Settings(ds=0.05, ds_max=0.1, max_steps=40)
    return problem, continue_orbits(problem, 0.0, hi, settings=settings, direction=up)


def family(model: Model, w: float, hi: float = 0.8, ntst: int = 20):
    """The primary branch of :func:`primary`."""
    return primary(model, w, ntst, hi)[1]


@pytest.fixture(scope="module")
def torus_branch():
    return family(torus_model(), W0 + 1.0)


@pytest.fixture(scope="module")
def flip_branch():
    return family(flip_model(), W)


def test_torus_located_by_its_defining_system(torus_branch):
    (ns,) = torus_branch.special_of("NS")
    T = 2 * np.pi / (W0 + 1.0)
    assert ns.data["located"] and abs(ns.params["nu"] - A) < 1e-9
    assert abs(ns.data["period"] - T) < 1e-10
    assert abs(ns.data["angle"] - OM2 * T) < 1e-8 and abs(ns.data["k"] - np.cos(OM2 * T)) < 1e-8
    mu = ns.data["multipliers"]
    assert np.min(np.abs(mu - np.exp(1j * OM2 * T))) < 1e-8
    assert not torus_branch.special_of("PD", "LPC", "BPC") and not torus_branch.notes


def test_period_doubling_located_by_its_defining_system(flip_branch):
    (pd,) = flip_branch.special_of("PD")
    assert pd.data["located"] and abs(pd.params["nu"] - A) < 1e-9
    assert abs(pd.data["period"] - np.pi) < 1e-10
    mu = np.sort_complex(pd.data["multipliers"])
    assert np.min(np.abs(mu + 1)) < 1e-8 and np.min(np.abs(mu + np.exp(-np.pi))) < 1e-8
    assert not flip_branch.special_of("NS", "LPC", "BPC")


def test_branch_point_of_cycles_detected_and_located():
    branch = family(pitchfork_model(), W)
    (bpc,) = branch.special_of("BPC")
    assert bpc.data["located"] and abs(bpc.params["nu"] - A) < 1e-9  # A: the closed form
    assert np.min(np.abs(bpc.data["multipliers"][:2] - 1)) < 1e-8  # 1 is double there
    assert not branch.special_of("PD", "NS", "LPC")


@pytest.mark.parametrize("ntst", [20, 130])  # G_u's kernel from an SVD (326 unknowns), by inverse iteration
def test_branch_switching_at_the_branch_point_of_cycles(ntst):
    """The family crossing the primary cycle at its BPC: zeta = alpha (cos phi, sin phi) with
    ``alpha^2 = nu - a mu`` (``mu = 1``), so ``max |p| = |alpha|``; the primary's period pi
    throughout, stable (the cubic saturates the unstable direction: the multiplier
    ``exp(-2 (nu - a) T)``), one half for each sign of alpha (its correlation with the phase)."""
    problem, branch = primary(pitchfork_model(), W, ntst)
    (bpc,) = branch.special_of("BPC")
    halves = []
    for sign in (1.0, -1.0):
        new = crossing_family(problem, branch, bpc)
        steps = Settings(ds=0.02, ds_max=0.05, max_steps=30)
        halves.append(continue_orbits(new, 0.0, 0.8, settings=steps, direction=sign * new.start_direction,
                                      exact_tangent=True))  # fmt: skip
    for half in halves:
        nu, p_max, p_min = half.column("nu"), half.column("max_p"), half.column("min_p")
        assert nu.max() == pytest.approx(0.8) and "bound nu = 0.8" in half.stop_reason
        assert np.max(np.abs(np.maximum(p_max, -p_min) ** 2 - (nu - A))) < 1e-7
        assert np.max(np.abs(half.column("period") - np.pi)) < 1e-9
        end = half.special[-1]
        assert (
            end.data["stable"]
            and abs(np.sort(np.abs(end.data["multipliers"]))[-2] - np.exp(-0.6 * np.pi)) < 1e-6
        )
    alpha = [
        np.mean(profile[:, 0] * profile[:, 2])
        for profile in (h.points[-1].u[:-2].reshape(-1, 4) for h in halves)
    ]
    assert alpha[0] * alpha[1] < 0  # the two halves: alpha > 0 and alpha < 0


def test_period_doubling_curve_is_nu_equals_a_mu(flip_branch):
    (pd,) = flip_branch.special_of("PD")
    plane = CurvePlane(["nu", "mu"], [(0.0, 2.0), (0.5, 2.0)])
    curve = cycle_bifurcation_curve(flip_model(), flip_branch, pd, plane, settings=CURVE_STEPS)
    mu, nu = curve.column("mu"), curve.column("nu")
    assert curve.kind == "PD" and mu.min() == pytest.approx(0.5) and mu.max() == pytest.approx(2.0)
    assert np.max(np.abs(nu - A * mu)) < 1e-8
    assert np.max(np.abs(curve.column("period") - np.pi)) < 1e-9
    assert np.max(np.abs(curve.column("max_x") ** 2 - mu)) < 1e-8
    assert max(p.info["critical_multiplier_error"] for p in curve.points) < 1e-8


def test_torus_curve_with_its_strong_resonances(torus_branch):
    """Along ``nu = a mu`` the angle ``2 pi om2 / (w0 + mu)`` passes pi at mu = 0.5 (1:2), 2 pi / 3 at
    mu = 1.5 (1:3) and pi / 2 at mu = 2.5 (1:4); between mu = 0.8 and 1.2 there is none. (At 1:2 the
    double multiplier -1 leaves the torus system singular, and R2 is interpolated by the secant
    search: to 1e-6.)"""
    (ns,) = torus_branch.special_of("NS")
    model = torus_model()
    plane = CurvePlane(["nu", "mu"], [(0.0, 2.0), (0.3, 3.0)])
    curve = cycle_bifurcation_curve(model, torus_branch, ns, plane, settings=CURVE_STEPS)
    found = {s.type: s for s in curve.special if s.type.startswith("R")}
    exact = np.arange(curve.n_points) != found["R2"].index  # every point but the interpolated R2
    mu, nu = curve.column("mu")[exact], curve.column("nu")[exact]
    assert curve.kind == "NS" and mu.max() == pytest.approx(3.0)
    assert np.max(np.abs(nu - A * mu)) < 1e-8
    assert np.max(np.abs(curve.column("period")[exact] - 2 * np.pi / (W0 + mu))) < 1e-9
    folded = np.abs(np.angle(np.exp(2j * np.pi * OM2 / (W0 + mu))))  # the angle reported, in [0, pi]
    assert np.max(np.abs(curve.column("angle")[exact] - folded)) < 1e-8
    assert sorted(found) == ["R2", "R3", "R4"]
    assert abs(found["R2"].params["mu"] - 0.5) < 1e-6 and abs(found["R2"].data["k"] + 1) < 1e-10
    assert abs(found["R3"].params["mu"] - 1.5) < 1e-8 and abs(found["R3"].data["k"] + 0.5) < 1e-10
    assert abs(found["R4"].params["mu"] - 2.5) < 1e-8 and abs(found["R4"].data["k"]) < 1e-10
    assert all(f"{r} at nu = {v}" in curve.notes[-1] for r, v in [("R3 (1:3)", 0.75), ("R4 (1:4)", 1.25)])
    assert "R2 (1:2) at nu = 0.25" in curve.notes[-1]
    plane = CurvePlane(["nu", "mu"], [(0.0, 2.0), (0.8, 1.2)])
    short = cycle_bifurcation_curve(model, torus_branch, ns, plane, settings=CURVE_STEPS)
    assert not [s for s in short.special if s.type.startswith("R")]
    assert short.notes[-1].startswith("no strong resonance (1:1 to 1:4)")


def test_defining_systems_have_exact_block_jacobians(flip_branch):
    """The block-built Jacobian of each system equals CasADi's Jacobian of the whole residual."""
    model, rng = torus_model(), np.random.default_rng(3)
    for kind in ("LPC", "PD", "NS", "BPC"):
        system = CycleBifurcationSystem(model, kind, ["nu"], ["linear"], 4, 3)
        u = rng.standard_normal(system.n_unknowns)
        d = rng.standard_normal(system.residual.size1_in(1))
        d[system.layout.mesh_block] = np.linspace(0, 1, 5)
        x = ca.SX.sym("u", system.n_unknowns)
        full = ca.Function("J", [x], [ca.jacobian(system.residual(x, d), x)])
        assert system.n_unknowns == system.n_equations
        assert np.max(np.abs(system.H_u(u, d).toarray() - np.array(full(u)))) < 1e-12


def test_study_curves_hand_period_doublings_to_their_curves(flip_branch):
    from flutter_casadi.studies.analyses import run_curves

    plane = CurvePlane(["nu", "mu"], [(0.0, 2.0), (0.9, 1.1)])
    found = run_curves(flip_model(), [flip_branch], ["PD"], plane, settings=CURVE_STEPS)
    (curve,) = found
    assert curve.kind == "PD" and curve.parent == (
        flip_branch.id,
        flip_branch.special.index(flip_branch.special_of("PD")[0]),
    )
    assert np.max(np.abs(curve.column("nu") - A * curve.column("mu"))) < 1e-8


def test_a_pair_crossing_the_unit_circle_is_told_from_real_multipliers_and_the_trivial_one():
    """A torus kept unlocated needs a complex pair to have crossed |mu| = 1 between the two orbits
    (the trivial multiplier 1 and real multipliers crossing do not count)."""
    from flutter_casadi.periodic.problem import _pair_crossed

    inside = np.array([1.0, 0.97 * np.exp(0.3j), 0.97 * np.exp(-0.3j), 0.5])
    outside = np.array([1.0, 1.02 * np.exp(0.3j), 1.02 * np.exp(-0.3j), 0.5])
    real_out = np.array([1.0, 0.97 * np.exp(0.3j), 0.97 * np.exp(-0.3j), 1.5])
    assert _pair_crossed(inside, outside) and _pair_crossed(outside, inside)
    assert not _pair_crossed(inside, real_out) and not _pair_crossed(outside, outside)


@pytest.mark.parametrize("kind", ["LPC", "NS"])
def test_eigenfunction_guess_does_not_depend_on_the_parameters_scale(kind):
    """On a log scale the orbit's parameter is ``q = log10 nu``: the eigenfunction guess is that of the
    orbit at ``nu`` (as on the linear scale), not at ``nu = q`` (which gave the gimballed model's
    torus systems a wrong start); for NS its angle is the exact ``om2 T``."""
    model, w, nu = torus_model(), W0 + 1.0, 0.4
    t = np.linspace(0.0, 2 * np.pi / w, 100)
    y = np.c_[np.cos(w * t), np.sin(w * t), 0 * t, 0 * t]
    problem = PeriodicProblem.from_orbit(model, {"nu": nu}, "nu", t, y, ntst=20, adaptations=0)
    x, k = problem.start, problem.parameter_index
    on_log = x.copy()
    on_log[k] = np.log10(x[k])
    guesses = []
    for scale, orbit in (("linear", x), ("log", on_log)):
        system = CycleBifurcationSystem(model, kind, ["nu"], [scale], 20, 4)
        data = system.layout.pack_data(problem.mesh, model.parameter_vector({"nu": nu}), problem.reference)
        guesses.append(system.initial_aux(orbit, data))
    np.testing.assert_allclose(guesses[1], guesses[0], atol=1e-9)
    if kind == "NS":
        assert guesses[1][-1] == pytest.approx(OM2 * 2 * np.pi / w, abs=1e-6)


def fold_torus_model() -> Model:
    """A Bautin oscillator ``g = mu + 2 r^2 - r^4`` (cycles ``s = r^2 = 1 +- sqrt(1 + mu)``, a fold at
    ``mu = -1``; multipliers 1 and ``exp(4 s (1 - s) T)``, ``T = 2 pi / W``) driving the torus subsystem
    (the pair ``exp((nu - a s) T +- i om2 T)``): the NS curve ``nu = a s`` touches the fold line
    ``mu = -1`` at the fold-torus point ``(mu, nu) = (-1, a)``."""

    def rhs(y, p):
        x, z, ps, ss = y[0], y[1], y[2], y[3]
        r2 = x**2 + z**2
        g, rate = p["mu"] + 2 * r2 - r2**2, p["nu"] - A * r2
        return [x * g - W * z, z * g + W * x, rate * ps - OM3 * ss, OM3 * ps + rate * ss]

    return Model(name="fold_torus", states=["x", "z", "p", "s"], params={"mu": -0.5, "nu": -0.2}, rhs=rhs)


def outer_cycle(param: str, lo: float, hi: float, up: bool):
    """The stable cycle ``s = 1 + sqrt(1/2)`` at ``mu = -1/2``, ``nu = -0.2``, continued in ``param``."""
    r = np.sqrt(1 + np.sqrt(0.5))
    t = np.linspace(0.0, 2 * np.pi / W, 100)
    y = np.c_[r * np.cos(W * t), r * np.sin(W * t), 0 * t, 0 * t]
    problem = PeriodicProblem.from_orbit(fold_torus_model(), None, param, t, y, ntst=20, adaptations=0)
    direction = (1.0 if up else -1.0) * np.eye(problem.layout.size)[problem.parameter_index]
    settings = Settings(ds=0.05, ds_max=0.1, max_steps=60)
    return continue_orbits(problem, lo, hi, settings=settings, direction=direction)


def test_fold_torus_point_on_the_torus_and_fold_curves_where_they_touch():
    """Both curves label LPNS at the closed form ``(-1, a)``; the NS curve ``nu = a s`` passes it on
    the family's other side (it turns in ``mu`` there), the fold curve runs along ``mu = -1``."""
    model = fold_torus_model()
    (ns,) = outer_cycle("nu", -0.5, 1.5, up=True).special_of("NS")
    assert ns.params["nu"] == pytest.approx(A * (1 + np.sqrt(0.5)), abs=1e-8)
    plane = CurvePlane(["nu", "mu"], [(0.0, 1.0), (-1.5, 0.0)])
    torus = cycle_bifurcation_curve(model, outer_cycle("nu", -0.5, 1.5, True), ns, plane, CURVE_STEPS)
    mu, nu = torus.column("mu"), torus.column("nu")
    s = nu / A
    assert np.max(np.abs(mu - (s**2 - 2 * s))) < 1e-8 and s.min() < 0.9  # past the fold's s = 1
    (lpns,) = torus.special_of("LPNS")
    assert lpns.params["mu"] == pytest.approx(-1.0, abs=1e-10) and lpns.data["located"]
    assert lpns.params["nu"] == pytest.approx(A, abs=1e-10)

    (lpc,) = outer_cycle("mu", -1.5, -0.1, up=False).special_of("LPC")
    plane = CurvePlane(["mu", "nu"], [(-1.5, 0.0), (-0.5, 1.5)])
    fold = cycle_bifurcation_curve(model, outer_cycle("mu", -1.5, -0.1, False), lpc, plane, CURVE_STEPS)
    assert np.max(np.abs(fold.column("mu") + 1.0)) < 1e-8
    assert fold.column("nu").min() < 0 and fold.column("nu").max() > 1  # along the whole line
    (lpns,) = fold.special_of("LPNS")
    assert lpns.params["nu"] == pytest.approx(A, abs=1e-10) and lpns.data["located"]
    assert lpns.data["angle"] == pytest.approx(2 * np.pi * OM3 / W, abs=1e-8)


def test_an_lpns_zero_not_taken_where_the_search_only_interpolated_is_said_in_the_notes(monkeypatch):
    """Where the corrector fails in the secant search its point is only interpolated; a fold-torus
    zero there whose pair does not lie on the unit circle is no LPNS, and the curve's notes say so."""
    from flutter_casadi.periodic import curves

    located = curves.locate_on_branch
    monkeypatch.setattr(curves, "locate_on_branch", lambda *a: (located(*a)[0], False))
    monkeypatch.setattr(curves, "torus_pair", lambda mu: None)  # as if the pair were off the circle
    model = fold_torus_model()
    (lpc,) = outer_cycle("mu", -1.5, -0.1, up=False).special_of("LPC")
    plane = CurvePlane(["mu", "nu"], [(-1.5, 0.0), (-0.5, 1.5)])
    fold = cycle_bifurcation_curve(model, outer_cycle("mu", -1.5, -0.1, False), lpc, plane, CURVE_STEPS)
    assert not fold.special_of("LPNS")
    (note,) = [n for n in fold.notes if n.startswith("LPNS zero")]
    nu = float(note.split("nu = ")[1].split(" ")[0].rstrip(":"))
    assert nu == pytest.approx(A, abs=1e-6) and "interpolated (the corrector failed)" in note
