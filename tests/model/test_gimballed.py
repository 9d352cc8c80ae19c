"""The gimballed-hub model against gimballed-model.md section 6 and against limits derived here."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from support import PROBLEMS, continuation_problem, model_fixture

from flutter_casadi import linear
from flutter_casadi.core.continuation import Settings
from flutter_casadi.equilibria.diagram import equilibrium_branches
from flutter_casadi.errors import InputError
from flutter_casadi.model.library import load_model
from flutter_casadi.model.library.gimballed import (
    DATUM,
    DOFS,
    KNOT,
    aerodynamic_coefficients,
    gimballed,
    gimballed_freeplay,
    inflow_integrals,
    matrices,
)
from flutter_casadi.model.stiffness import atan_freeplay, atan_freeplay_slope_at_zero
from flutter_casadi.periodic import PeriodicProblem, continue_orbits

NAMES = ("Mmu", "Mzd", "Ml", "Mbd", "Mth", "Hmu", "Hth", "Tl", "Qmu", "Qzd", "Qth")
COEFFICIENTS = {
    0.703534: (0.114906, 0.083107, -0.118128, -0.092206, 0.173046, 0.284690, 0.315195, -0.163326,
               0.128480, 0.080840, 0.173497),
    1.402826: (0.146497, 0.108376, -0.077256, -0.061213, 0.266723, 0.652523, 1.061873, -0.104430,
               0.314808, 0.205510, 0.549997),
}  # fmt: skip
DATUM_EIGENVALUES = {  # mode: (s in /rev, damping ratio)
    "beta low": (-0.324238 + 0.065838j, 0.98000),
    "z0": (-0.161855 + 0.123837j, 0.79420),
    "zeta low": (-0.100375 + 0.180107j, 0.48681),
    "q1": (-0.010192 + 0.499368j, 0.02041),
    "q2": (-0.029520 + 0.799509j, 0.03690),
    "p": (-0.014117 + 0.873316j, 0.01616),
    "beta0": (-0.211568 + 1.903985j, 0.11044),
    "beta high": (-0.250089 + 1.941586j, 0.12775),
    "zeta high": (-0.136570 + 2.260025j, 0.06032),
}
# frequency Im s (/rev) and damping ratio vs airspeed (kt); z0 is real from 300 kt
FREQUENCY = """
mode           25     100     200     251     300     400     500     600
q1          .5098   .5078   .5030   .4993   .4948   .4823   .4672   .4531
q2          .8114   .8086   .8029   .7995   .7956   .7824   .7585   .7287
p           .9071   .8994   .8838   .8733   .8619   .8386   .8212   .8113
beta_low    .0976   .0925   .0764   .0658   .0617   .1100   .2180   .3563
beta_high  1.9034  1.9116  1.9272  1.9417  1.9609  2.0120  1.9625  1.8650
zeta_low    .2984   .2794   .2212   .1799   .1412   .0922   .0713   .0621
zeta_high  2.3577  2.3429  2.2959  2.2598  2.2154  2.0981  2.0600  2.0462
beta0      1.9205  1.9149  1.9085  1.9040  1.9004  1.8966  1.8963  1.8981
z0          .1993   .1976   .1684   .1235
"""
DAMPING = """
mode           25     100     200     251     300     400     500     600
q1          .0117   .0141   .0185   .0204   .0215   .0179  -.0000  -.0352
q2          .0429   .0415   .0386   .0369   .0355   .0324   .0192  -.0073
p           .0125   .0142   .0161   .0162   .0151   .0091   .0039   .0028
beta_low    .9266   .9374   .9659   .9801   .9872   .9800   .9584   .9371
beta_high   .1244   .1233   .1233   .1278   .1335   .1736   .2395   .2946
zeta_low    .0066   .0992   .3449   .4875   .5989   .7173   .7657   .7853
zeta_high   .0013   .0135   .0431   .0604   .0765   .0842   .0677   .0601
beta0       .1495   .1409   .1228   .1104   .0998   .0806   .0649   .0525
z0          .0117   .1676   .5570   .7954
"""
BOUNDARY = {0.4: (0.39745, 0.42146), 0.6: (0.40470, 0.42599), 1.0: (0.40543, 0.42686)}  # K_q2: (K_p, omega)
FREEPLAY = {
    0.01: (4.243623e-7, 7.508e4, 9.366e5),
    0.007: (1.455652e-7, 2.189e5, 2.730e6),
    0.005: (5.305006e-8, 6.006e5, 7.492e6),
    0.001: (4.244127e-10, 7.507e7, 9.365e8),
}  # e/d: sigma, BP, HB0
BP_LINEAR, HB0_LINEAR = 0.031863, 0.397454

model = model_fixture("gimballed")


@pytest.fixture(scope="module")
def airspeed(model):
    """The spec's table procedure: labels at 25 kt, then 1-kt steps to 650 kt."""
    return linear.sweep(model, "V", np.arange(25.0, 651.0) * KNOT)


def eigenvalues(model, **params) -> np.ndarray:
    J = np.array(model.jacobian(np.zeros(model.n_states), model.parameter_vector(params))[0])
    return np.linalg.eigvals(J)


def upper(lam: np.ndarray) -> np.ndarray:
    """The members with Im >= 0, by frequency."""
    lam = lam[lam.imag >= 0]
    return lam[np.argsort(lam.imag)]


# ---- model and aerodynamic coefficients ---------------------------------------------------------


def test_registered_with_reconstruction_note():
    for name in ("gimballed", "gimballed-freeplay"):
        m = load_model(name)
        assert m.states[:9] == DOFS and m.states[9] == "b1C_dot"
        assert "RECONSTRUCTION" in m.description and "I_p, I_q1p" in m.description
    assert set(load_model("gimballed-freeplay").params) == {*DATUM, "delta", "eps_ratio"}


@pytest.mark.parametrize("lam", COEFFICIENTS)
def test_coefficient_table(lam):
    c = aerodynamic_coefficients(lam)
    assert [round(float(c[k]), 6) for k in NAMES] == pytest.approx(COEFFICIENTS[lam], abs=1.1e-6)
    assert c["Ql"] == -c["Mmu"] and c["Qbd"] == -c["Mzd"]


@pytest.mark.parametrize("lam", [0.05, 0.703534, 1.402826])
def test_inflow_integrals_by_quadrature(lam):
    for n, closed in enumerate(inflow_integrals(lam)):
        assert closed == pytest.approx(quad(lambda r, n=n: r**n / np.hypot(r, lam), 0, 1)[0], rel=1e-12)


def test_hover_limits():
    # lam -> 0: I_n -> 1/n (n >= 1) and lam^2 I0 -> 0, so the moments tend to the hover values of
    # the r-weighted strip integrals, and the inflow terms vanish like lam or lam^2.
    lam = 1e-7
    c = aerodynamic_coefficients(lam)
    hover = {"Mth": 1 / 8, "Mbd": -1 / 8, "Ml": -1 / 6, "Tl": -1 / 4}
    slopes = {"Mmu": 1 / 4, "Mzd": 1 / 6, "Hth": 1 / 4, "Qth": 1 / 6, "Ql": -1 / 4, "Qbd": -1 / 6}
    assert {k: c[k] for k in hover} == pytest.approx(hover, rel=1e-12)
    assert {k: c[k] / lam for k in slopes} == pytest.approx(slopes, rel=1e-6)
    assert {k: c[k] / lam**2 for k in ("Qmu", "Qzd")} == pytest.approx({"Qmu": 1 / 2, "Qzd": 1 / 4}, rel=1e-6)
    assert c["Hmu"] == pytest.approx(lam**2 * np.log(2 / lam) / 2, rel=1e-10)  # asinh(1/lam) ~ ln(2/lam)


# ---- eigenvalues ---------------------------------------------------------------------------------


def test_datum_eigenvalues(model):
    expected = sorted(DATUM_EIGENVALUES.values(), key=lambda v: v[0].imag)
    lam = upper(eigenvalues(model))
    assert lam == pytest.approx([s for s, _ in expected], abs=1e-6)
    assert -lam.real / abs(lam) == pytest.approx([z for _, z in expected], abs=1e-5)
    assert lam.real.max() == pytest.approx(-0.010192, abs=1e-6)
    at_datum = linear.sweep(model, "V", [DATUM["V"]])  # the labelling rule, applied at 129 m/s
    named = dict(zip(at_datum.mode_names, at_datum.eigenvalues[0], strict=True))
    assert named == pytest.approx({k: s for k, (s, _) in DATUM_EIGENVALUES.items()}, abs=1e-6)


def test_in_vacuo_is_conservative(model):
    lam = eigenvalues(model, gamma=0, C_q1=0, C_q2=0, C_p=0, c_zeta0=0)
    assert np.abs(lam.real).max() < 1e-12


def test_rotation_sense_mirror(model):
    e = DATUM["e_q1"]
    assert np.sort_complex(eigenvalues(model, e_q1=-e, e_q2=-e)) == pytest.approx(
        np.sort_complex(eigenvalues(model)), abs=1e-12
    )


def test_clamped_wing_rotor_frequencies(model):
    # In vacuo on a (nearly) rigid wing: a rotating natural frequency nu of the gimbal tilt or the
    # cyclic lag appears in the non-rotating frame at |1 - nu| and 1 + nu; coning at nu_beta0, z0 at nu_zeta0.
    nu_b, nu_z = 1.25, DATUM["nu_zeta"]
    stiff = {"K_q1": 1e10, "K_q2": 1e10, "K_p": 1e10, "gamma": 0, "c_zeta0": 0, "nu_beta": nu_b}
    lam = upper(eigenvalues(model, **stiff))[:6]
    expected = [1 - nu_b, nu_z - 1, 1 + nu_b, 1 + nu_z, DATUM["nu_beta0"], DATUM["nu_zeta0"]]
    assert lam.imag == pytest.approx(sorted(abs(w) for w in expected), rel=1e-6)


def test_rigid_rotor_gyroscopic_limit(model):
    # nu_beta -> oo locks the gimbal: the rotor becomes a rigid disc on the hub with diametral inertia
    # (N/2) I_b and polar inertia N I_b, i.e. 1 and 2 in wing-row units. The hub moment -dH/dt of
    # H = 2 along +z, with hub rates e2 q2' about x and p' about y, gives the gyroscopic coupling
    # C[p, q2] = -2 e2, C[q2, p] = +2 e2 and the added inertia M[p, p] += 1, M[q2, q2] += e2^2.
    vacuum = {"gamma": 0, "C_q1": 0, "C_q2": 0, "C_p": 0}
    M, C, K = matrices(vacuum)
    keep = [DOFS.index(d) for d in DOFS if d not in ("b1C", "b1S")]
    M, C, K = (A[np.ix_(keep, keep)] for A in (M, C, K))
    iq2, ip, e2 = keep.index(DOFS.index("q2")), keep.index(DOFS.index("p")), DATUM["e_q2"]
    M[ip, ip] += 1
    M[iq2, iq2] += e2**2
    C[ip, iq2] -= 2 * e2
    C[iq2, ip] += 2 * e2
    n = len(keep)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    rigid = upper(np.linalg.eigvals(A))
    error = {}
    for nu in (1e2, 1e3):
        full = upper(eigenvalues(model, nu_beta=nu, **vacuum))
        assert full[-2:].imag.min() > nu  # the gimbal modes, now far away
        error[nu] = np.abs(full[:-2] - rigid).max()
    assert error[1e3] < 1e-6 and 50 < error[1e2] / error[1e3] < 200  # a limit, converging like 1/nu^2


def table(text: str) -> tuple[list[float], dict[str, list[float]]]:
    """``(columns, {mode: values})`` of a whitespace table whose first row is the header."""
    head, *rows = (line.split() for line in text.strip().splitlines())
    return [float(k) for k in head[1:]], {r[0].replace("_", " "): [float(x) for x in r[1:]] for r in rows}


def test_airspeed_table(airspeed):
    knots, frequency = table(FREQUENCY)
    _, damping = table(DAMPING)
    assert sorted(airspeed.mode_names) == sorted(frequency)
    rows = [int(np.flatnonzero(np.isclose(airspeed.values, k * KNOT))[0]) for k in knots]
    for name in frequency:
        lam = airspeed.eigenvalues[rows, airspeed.mode_names.index(name)]
        n = len(frequency[name])
        assert lam[:n].imag == pytest.approx(frequency[name], abs=5.01e-5), name
        assert -lam[:n].real / abs(lam[:n]) == pytest.approx(damping[name], abs=5.01e-5), name
        assert np.all(lam[n:].imag == 0), name  # z0 turns real
    assert airspeed.eigenvalues[rows[-2], airspeed.mode_names.index("q1")].real > 0  # the -.0000 at 500 kt


def test_onsets(airspeed):
    found = [(c.mode, c.type, c.value / KNOT, c.omega) for c in airspeed.crossings()]
    assert [f[:2] for f in found] == [("q1", "hopf"), ("q2", "hopf")]  # none other below 650 kt
    assert found[0][2] == pytest.approx(499.92, abs=0.005) and found[0][3] == pytest.approx(0.4672, abs=5e-5)
    assert found[1][2] == pytest.approx(574.94, abs=0.005) and found[1][3] == pytest.approx(0.7363, abs=5e-5)
    assert found[0][2] * KNOT == pytest.approx(257.18, abs=0.005)


def test_windmilling_onsets(model):
    sw = linear.sweep(model, "V", np.arange(25.0, 651.0, 5.0) * KNOT, {"nu_zeta0": 0.0})
    assert [c.value / KNOT for c in sw.crossings()] == pytest.approx([500.5, 573.5], abs=0.05)


# ---- linear stability in K_p ---------------------------------------------------------------------


def test_linear_boundary_in_kp(model):
    for kq2, (kp, omega) in BOUNDARY.items():
        sw = linear.sweep(model, "K_p", np.linspace(0.0, 1.0, 101), {"K_q2": kq2})
        hopf = [c for c in sw.crossings() if c.type == "hopf"]
        assert len(hopf) == 1 and hopf[0].direction == -1  # stable above
        assert hopf[0].value == pytest.approx(kp, abs=1e-5)
        assert hopf[0].omega == pytest.approx(omega, abs=1e-5)
    for kp in (2.0, 1000.0):
        assert eigenvalues(model, K_q2=0.4, K_p=kp).real.max() < 0
    sw = linear.sweep(model, "K_p", np.linspace(0.2, 0.45, 126), {"K_q2": 0.2})
    changes = [c.value for c in sw.crossings() if c.type == "hopf"]
    assert changes == pytest.approx([0.27081, 0.32419, 0.37111], abs=1e-5)


def test_torsion_divergence_and_bp(model):
    def det_k(kp: float) -> float:
        return np.linalg.det(matrices({"K_q2": 0.4, "K_p": kp})[2])

    d0, d1 = det_k(0.0), det_k(1.0)  # affine in K_p
    assert -d0 / (d1 - d0) == pytest.approx(BP_LINEAR, abs=5e-7)
    for kq2 in (0.2, 0.6, 1.0):
        d0, d1 = (np.linalg.det(matrices({"K_q2": kq2, "K_p": k})[2]) for k in (0.0, 1.0))
        kp = -d0 / (d1 - d0)
        assert 0.03185 - 5e-6 <= kp <= 0.03187 + 5e-6

    def unstable(kp: float) -> tuple[int, int]:
        lam = eigenvalues(model, K_q2=0.4, K_p=kp)
        return int(np.sum((lam.real > 0) & (lam.imag == 0))), int(np.sum((lam.real > 0) & (lam.imag != 0)))

    # torsion divergence; a second real root past BP; the two merged into a complex pair until HB0
    assert [unstable(k) for k in (0.02, 0.035, 0.3, 0.4)] == [(1, 0), (2, 0), (0, 2), (0, 0)]


# ---- freeplay: the zero branch -------------------------------------------------------------------


@pytest.mark.parametrize("ratio", FREEPLAY)
def test_freeplay_zero_branch(model, ratio):
    fp = gimballed_freeplay()
    sigma, bp_table, hb_table = FREEPLAY[ratio]
    s = atan_freeplay_slope_at_zero(1.0, ratio)
    assert s == pytest.approx(sigma, rel=2e-7)
    # the Jacobian at p = 0 is the linear one with 3.595 K_p -> 3.595 K_p sigma
    lin = eigenvalues(model, K_q2=0.4, K_p=0.2)
    nonlin = eigenvalues(fp, K_q2=0.4, K_p=0.2 / s, eps_ratio=ratio)
    # ... up to the cancellation of Eq. 13 at p = 0, ~eps/r^3 relative in M'(0)
    assert np.sort_complex(nonlin) == pytest.approx(np.sort_complex(lin), abs=1e-15 / ratio**3)

    def spectrum(log_kp: float) -> np.ndarray:  # continued in log K_p: BP and HB0 lie at 1e4 ... 1e9
        return eigenvalues(fp, K_q2=0.4, K_p=np.exp(log_kp), eps_ratio=ratio)

    def det(log_kp: float) -> float:
        return float(np.prod(spectrum(log_kp)).real)

    def growth(log_kp: float) -> float:
        return spectrum(log_kp).real.max()

    bp = np.exp(brentq(det, np.log(0.5 * BP_LINEAR / s), np.log(2 * BP_LINEAR / s), xtol=1e-12))
    hb = np.exp(brentq(growth, np.log(0.5 * HB0_LINEAR / s), np.log(2 * HB0_LINEAR / s), xtol=1e-12))
    assert bp * s == pytest.approx(BP_LINEAR, abs=5e-7) and float(f"{bp:.3e}") == bp_table
    assert hb * s == pytest.approx(HB0_LINEAR, rel=1e-5) and float(f"{hb:.3e}") == hb_table  # table digits
    # unstable below HB0, stable above
    assert growth(np.log(0.9 * hb)) > 0 > growth(np.log(1.1 * hb))
    # the continuation engine on the zero branch, in log10 K_p over 1e3 ... 1e10
    start = {"K_q2": 0.4, "K_p": 1e4, "eps_ratio": ratio}
    (branch,) = equilibrium_branches(fp, "K_p", 1e3, 1e10, start, switch=False, scale="log")
    found = {sp.type: sp for sp in branch.special if sp.type in ("BP", "HB")}
    assert [sp.type for sp in branch.special] == ["EP", "BP", "HB", "EP"]
    assert not found["BP"].data["stable"] and found["HB"].data["stable"]
    assert found["BP"].params["K_p"] == pytest.approx(bp, rel=1e-6)
    assert found["HB"].params["K_p"] == pytest.approx(hb, rel=1e-6)
    assert found["HB"].data["omega"] == pytest.approx(BOUNDARY[0.4][1], abs=1e-5)


def test_mode_shapes_follow_continuity_to_the_onsets():
    """Figure 6's mode shapes: the q1 and q2 modes taken from the tracked sweep at their onsets."""
    sweep = linear.sweep(gimballed(), "V", np.arange(25.0, 601.0) * KNOT)
    for name, speed_kt, frequency in (("q1", 499.92, 0.4672), ("q2", 574.94, 0.7363)):
        (lam,) = sweep.mode_at(name, speed_kt * KNOT).eigenvalues
        assert abs(lam.real) < 2e-4 and lam.imag == pytest.approx(frequency, abs=2e-4)
    with pytest.raises(InputError, match="no mode"):
        sweep.mode_at("q9", 100.0)


# ---- freeplay: periodic orbits (figure 15) -------------------------------------------------------


@pytest.fixture(scope="module")
def hb0():
    """HB0 of the zero branch at e/d = 0.01, K_q2 = 0.4 (continued in log K_p)."""
    fp = gimballed_freeplay()
    start = {"K_q2": 0.4, "K_p": 1e5, "eps_ratio": 0.01}
    (branch,) = equilibrium_branches(fp, "K_p", 1e4, 1e7, start, switch=False, scale="log")
    return fp, start, next(sp for sp in branch.special if sp.type == "HB")


def test_orbits_from_hb0_start_at_the_hopf_frequency(hb0):
    """18-state orbits from HB0, continued in log10 K_p: the first orbit has the Hopf period and
    parameter to O(amplitude^2), the trivial multiplier is 1, and the family grows toward small K_p
    (where the zero branch is unstable), stable."""
    fp, start, hb = hb0
    omega, kp = hb.data["omega"], hb.params["K_p"]
    problem = PeriodicProblem.from_hopf(
        fp, {**start, **hb.params}, "K_p", hb.state, hb.data["eigenvector"], omega, 1e-5, ntst=40, scale="log"
    )
    first = problem.point(problem.start)
    assert first.values["period"] == pytest.approx(2 * np.pi / omega, rel=1e-6)
    assert first.values["K_p"] == pytest.approx(kp, rel=1e-3)
    settings = Settings(ds=1e-5, ds_max=1e-3, max_steps=4, corrector="newton")  # amplitude ~ ds
    branch = continue_orbits(problem, 1e4, 1e7, settings=settings)
    assert branch.n_points == 5
    assert np.all(np.diff(branch.column("K_p")) < 0) and np.all(np.diff(branch.column("max_p")) > 0)
    for point in branch.points:
        assert point.info["trivial_multiplier_error"] < 1e-6
        assert point.stable


def test_orbit_on_log_scale_is_the_orbit_on_linear_scale(hb0):
    """The same orbit corrected at fixed K_p with K_p carried as log10 K_p and as K_p itself."""
    fp, start, hb = hb0
    orbits = {}
    for scale in ("log", "linear"):
        problem = PeriodicProblem.from_hopf(
            fp, {**start, **hb.params}, "K_p", hb.state, hb.data["eigenvector"], hb.data["omega"], 1e-3,
            ntst=40, scale=scale,
        )  # fmt: skip
        orbits[scale] = problem.point(problem.start)
    log, lin = orbits["log"], orbits["linear"]
    assert log.values["K_p"] == pytest.approx(lin.values["K_p"], rel=1e-9)
    assert log.values["period"] == pytest.approx(lin.values["period"], rel=1e-9)
    assert log.values["max_p"] == pytest.approx(lin.values["max_p"], rel=1e-7)
    assert np.abs(log.spectrum[:3]) == pytest.approx(np.abs(lin.spectrum[:3]), rel=1e-6)


def test_torsional_stiffness_panel(tmp_path):
    """Figure 16's second panel: M'(0) against e/d from a problem file, against the derivative of the
    moment law itself (CasADi AD at p = 0) and its series (4/(3 pi)) K r^3 (1 - 6 r^2 / 5)."""
    import casadi as ca

    from flutter_casadi.studies.run import run_problem

    path = tmp_path / "stiffness.toml"
    path.write_text(
        'model = "gimballed-freeplay"\n[[analysis]]\nid = "s"\nkind = "profile"\nquantity = "slope-at-zero"\n'
        "K = 3.595\nratio_range = [1e-3, 2e-2]\n"
    )
    result = run_problem(path, tmp_path / "out")
    assert result.figure.is_file()
    arrays = np.load(tmp_path / "out" / "profile_s.npz")
    ratio, slope = arrays["eps_ratio"], arrays["slope"]
    assert ratio[0] == pytest.approx(1e-3) and ratio[-1] == pytest.approx(2e-2)
    a, r = ca.SX.sym("a"), ca.SX.sym("r")
    derivative = ca.Function("dM", [a, r], [ca.jacobian(atan_freeplay(a, 3.595, 1.0, r), a)])
    assert slope == pytest.approx([float(derivative(0.0, x)) for x in ratio], rel=1e-6)
    assert slope[0] == pytest.approx(3.595 * 4 / (3 * np.pi) * 1e-9 * (1 - 6e-6 / 5), rel=1e-8)


@pytest.mark.slow
def test_fig15_orbit_families_end_to_end(tmp_path):
    """problems/fig15.toml at e/d = 0.010 only, with shorter families: the bowtie family
    leaves HB0 at its period toward small K_p, stable up to its first fold of cycles, unstable past
    it, inside the deadband; the main branches' Hopf points start families too; the trivial
    multiplier of each family's end orbits is 1."""
    import json

    from flutter_casadi.studies.run import run_problem

    text = (PROBLEMS / "fig15.toml").read_text()
    head, rest = text.split('[[analysis]]\nid = "ed007"', 1)
    panels = rest[rest.index("[figure]") :]
    panels = panels[: panels.index('[[panel]]\nanalysis = "ed007"')]
    head = head.replace("max_steps = 100", "max_steps = 60")  # NTST 40 misses the trivial multiplier by 3e-2
    path = tmp_path / "fig15.toml"
    path.write_text(head + panels)
    run_problem(path, tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    equilibria = [b for b in summary["branches"] if b["kind"] == "equilibrium"]
    cycles = [b for b in summary["branches"] if b["kind"] == "periodic"]
    hopf = {b["id"]: [s for s in b["special_points"] if s["type"] == "HB"] for b in equilibria}
    zero = next(i for i, b in enumerate(equilibria) if any(s["type"] == "BP" for s in b["special_points"]))
    (hb0,) = hopf[equilibria[zero]["id"]]
    bowtie = next(b for b in cycles if b["parent"][0] == equilibria[zero]["id"])
    arrays = np.load(tmp_path / "out" / bowtie["arrays"])
    assert arrays["period"][0] == pytest.approx(2 * np.pi / hb0["omega"], rel=2e-3)
    assert arrays["K_p"][0] == pytest.approx(hb0["params"]["K_p"], rel=0.15)
    fold = next(sp for sp in bowtie["special_points"] if sp["type"] == "LPC")  # the first fold of cycles
    k = fold["index"]
    assert np.all(np.diff(arrays["K_p"][: k + 1]) < 0) and np.all(arrays["stable"][:k])
    assert not arrays["stable"][k + 2] and np.max(arrays["max_p"]) < np.deg2rad(0.1)  # inside the deadband
    assert len(cycles) >= 3  # the bowtie and families from the main branches' Hopf points
    for b in cycles:
        assert b["n_points"] > 5
        for sp in b["special_points"]:  # at folds two multipliers near 1 split: ends only
            mu = np.array([complex(*pair) for pair in sp["multipliers"]])
            assert sp["type"] != "EP" or np.min(np.abs(mu - 1)) < 1e-4


@pytest.mark.parametrize(
    "line, message",
    [
        ("orbit_bounds = { pp = 0.1 }", "orbit_bounds: model 'gimballed-freeplay' has no state 'pp'"),
        ("orbit_bounds = { p = -1 }", "orbit_bounds: expected a table {NAME = B} of positive bounds"),
    ],
)
def test_orbit_bounds_key_checked(tmp_path, line, message):
    from flutter_casadi.studies.problem_file import load_problem_file

    path = tmp_path / "bad.toml"
    path.write_text(continuation_problem("gimballed-freeplay", "a", "K_p", (0.1, 1.0), line))
    with pytest.raises(InputError, match=message.replace("{", r"\{").replace("}", r"\}")) as error:
        load_problem_file(path)
    assert "\n" not in str(error.value)
