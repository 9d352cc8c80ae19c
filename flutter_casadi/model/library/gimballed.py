"""The gimballed-hub proprotor on a cantilever wing: Johnson's 9-DoF model (paper section 2.2).

**Reconstruction.** The paper does not print its equations (it cites Johnson, NASA TN D-7677, Eq. 198);
these are the reconstruction of ``spec/gimballed-model.md``, derived in Johnson's formulation and
implemented exactly as written there. ``I_p`` and ``I_q1p`` are calibrated (with ``nu_zeta0 = 0.2``
chosen) to the paper's two onsets, q1 at 500 kt and q2 at 575 kt; nothing else is fitted. Left out:
wing sweep, blade structural damping, wing aerodynamics, trim thrust and drag, precone.

Degrees of freedom ``X = [b1C, b1S, z1C, z1S, b0, z0, q1, q2, p]``: gimbal tilt and cyclic lag
(multiblade, N = 3), coning, rotor-speed perturbation, wing beam and chord tip deflections (units of R)
and wing torsion. Time is the rotor azimuth ``psi = Omega t``, so eigenvalues are per rev::

    M X'' + C X' + K X + R(X) = 0,      Y = [X, X'],   Y' = [X', -M^-1 (C X' + K X + R)]

with M (not symmetric), C, K listed row by row in :func:`_entries`. Rotor rows are normalised by
``I_b Omega^2``, wing rows by ``(N/2) I_b Omega^2``. The quasi-steady strip-theory coefficients
(``Mmu, Mzd, ...``, :func:`aerodynamic_coefficients`) depend on ``lam = Vb = V/(Omega R)`` only.
``gimballed-freeplay`` removes the structural term ``3.595 K_p p`` of K[p, p] (its aerodynamic part
stays) and adds ``R_p = atan_freeplay(p, 3.595 K_p, delta, eps_ratio delta)`` (paper Eq. 13).

Signs: hub x up, y outboard, z forward along the shaft, rotor spinning about +z; flap positive forward,
lag positive against the rotation; q1 tip up, q2 tip forward, p nose up. Pitch-flap coupling
``theta = -K_pf beta`` acts on the gimbal tilt only. ``(e_q1, e_q2) -> (-e_q1, -e_q2)`` is the other
rotation sense, with the same eigenvalues.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import cache

import casadi as ca
import numpy as np

from ..ode import Model
from ..piecewise import DEADBAND_REGIONS, PiecewiseModel, deadband_model
from ..stiffness import atan_freeplay, bilinear_freeplay_piece

KNOT = 1852 / 3600  # m/s
DOFS = ("b1C", "b1S", "z1C", "z1S", "b0", "z0", "q1", "q2", "p")
WING_STIFFNESS = {"q1": 18.72, "q2": 50.7, "p": 3.595}  # normalised datum stiffnesses; K_* are ratios

DATUM = {
    "V": 129.0, "Omega": 48.0, "R": 3.82, "h": 1.31,
    "K_q1": 1.0, "K_q2": 1.0, "K_p": 1.0, "C_q1": 0.880, "C_q2": 2.670, "C_p": 0.093,
    "I_beta": 1.0, "I_beta0": 0.779, "I_zeta": 0.670, "I_zeta0": 1.0,
    "gamma": 3.83, "K_pf": -0.268,
    "nu_beta": 1.0, "nu_beta0": 1.9, "nu_zeta": 1.3, "nu_zeta0": 0.2, "c_zeta0": 0.0,
    "S_zeta": 1.0, "S_beta0": 1.1, "I_q1": 70.0, "I_q2": 76.5, "I_p": 4.86, "I_q1p": 4.93,
    "e_q1": 1.255, "e_q2": 1.255,
}  # fmt: skip
FREEPLAY_DATUM = {"delta": float(np.deg2rad(0.1)), "eps_ratio": 0.01}

_NORM = "normalised"
UNITS = {
    **{d: "rad" for d in DOFS if d not in ("q1", "q2")}, "q1": "R", "q2": "R",
    **{f"{d}_dot": "rad/rad(psi)" for d in DOFS if d not in ("q1", "q2")},
    "q1_dot": "R/rad(psi)", "q2_dot": "R/rad(psi)",
    "V": "m/s", "Omega": "rad/s", "R": "m", "h": "m", "K_q1": "-", "K_q2": "-", "K_p": "-",
    **{k: _NORM for k in ("C_q1", "C_q2", "C_p", "c_zeta0", "S_zeta", "S_beta0")},
    **{k: "I_b" for k in ("I_beta", "I_beta0", "I_zeta", "I_zeta0")},
    **{k: _NORM for k in ("I_q1", "I_q2", "I_p", "I_q1p")},
    "gamma": "-", "K_pf": "-", "nu_beta": "/rev", "nu_beta0": "/rev", "nu_zeta": "/rev", "nu_zeta0": "/rev",
    "e_q1": "-", "e_q2": "-", "delta": "rad", "eps_ratio": "-",
}  # fmt: skip

STATUS = (
    "RECONSTRUCTION of Johnson's equations (paper prints none; spec gimballed-model.md); "
    "calibrated: I_p, I_q1p to the q1/q2 onsets at 500/575 kt, with nu_zeta0 = 0.2 chosen; time = azimuth psi"
)


def _lib(x):
    return ca if isinstance(x, (ca.SX, ca.MX)) else np


def inflow_integrals(lam):
    """``I_n = int_0^1 r^n / sqrt(r^2 + lam^2) dr`` for n = 0..4, in closed form (SX or float)."""
    lib = _lib(lam)
    S, I0 = lib.sqrt(1 + lam**2), lib.arcsinh(1 / lam)
    I2 = (S - lam**2 * I0) / 2
    I3 = S * (1 + lam**2) / 3 - lam**2 * S + 2 * lam**3 / 3
    I4 = S * (2 - 3 * lam**2) / 8 + 3 * lam**4 * I0 / 8
    return I0, S - lam, I2, I3, I4


def aerodynamic_coefficients(lam) -> dict:
    """Quasi-steady coefficients of the high-inflow case (trim alpha = c_d = 0), ``lam = V/(Omega R)``.

    ``Mmu = lam I2/2, Mzd = lam I3/2, Ml = -I3/2, Mbd = -I4/2, Mth = (I4 + lam^2 I2)/2,
    Hmu = lam^2 I0/2, Hth = lam (I2 + lam^2 I0)/2, Tl = -I2/2, Qmu = lam^2 I1/2, Qzd = lam^2 I2/2,
    Ql = -Mmu, Qbd = -Mzd, Qth = lam (I3 + lam^2 I1)/2``. SX or float; lam > 0 (hover is the limit).
    """
    I0, I1, I2, I3, I4 = inflow_integrals(lam)
    c = {
        "Mmu": lam * I2 / 2, "Mzd": lam * I3 / 2, "Ml": -I3 / 2, "Mbd": -I4 / 2,
        "Mth": (I4 + lam**2 * I2) / 2, "Hmu": lam**2 * I0 / 2, "Hth": lam * (I2 + lam**2 * I0) / 2,
        "Tl": -I2 / 2, "Qmu": lam**2 * I1 / 2, "Qzd": lam**2 * I2 / 2, "Qth": lam * (I3 + lam**2 * I1) / 2,
    }  # fmt: skip
    return {**c, "Ql": -c["Mmu"], "Qbd": -c["Mzd"]}


def _entries(p: Mapping, freeplay: bool) -> dict[str, dict[str, dict[str, object]]]:
    """``{matrix: {row: {column: value}}}``, the nonzero entries of M, C, K (spec section 3)."""
    Vb = p["V"] / (p["Omega"] * p["R"])
    a = aerodynamic_coefficients(Vb)
    g, hb, e1, e2, Kf = p["gamma"], p["h"] / p["R"], p["e_q1"], p["e_q2"], p["K_pf"]
    Ib, Ib0, Iz, Iz0 = p["I_beta"], p["I_beta0"], p["I_zeta"], p["I_zeta0"]
    kb, kz = Ib * (p["nu_beta"] ** 2 - 1), Iz * (p["nu_zeta"] ** 2 - 1)
    kz0, Sz, Sb, cz = Iz0 * p["nu_zeta0"] ** 2, p["S_zeta"], p["S_beta0"], p["c_zeta0"]
    Mmu, Mzd, Ml, Mbd, Mth = (g * a[k] for k in ("Mmu", "Mzd", "Ml", "Mbd", "Mth"))
    Hmu, Hth, Tl = (g * a[k] for k in ("Hmu", "Hth", "Tl"))
    Qmu, Qzd, Ql, Qbd, Qth = (g * a[k] for k in ("Qmu", "Qzd", "Ql", "Qbd", "Qth"))  # all times gamma
    kq1, kq2 = WING_STIFFNESS["q1"] * p["K_q1"], WING_STIFFNESS["q2"] * p["K_q2"]
    kp = 0 if freeplay else WING_STIFFNESS["p"] * p["K_p"]  # freeplay: the structural part goes to R
    Cq1, Cq2, Cp, Iq1, Iq2, Ip, Iq1p = (p[k] for k in ("C_q1", "C_q2", "C_p", "I_q1", "I_q2", "I_p", "I_q1p"))
    # fmt: off
    M = {
        "b1C": {"b1C": Ib, "p": -Ib},
        "b1S": {"b1S": Ib, "q2": e2 * Ib},
        "z1C": {"z1C": Iz, "q2": e2 * hb * Sz},
        "z1S": {"z1S": Iz, "q1": Sz, "p": hb * Sz},
        "b0": {"b0": Ib0, "q2": Sb},
        "z0": {"z0": Iz0, "q1": e1 * Iz0},
        "q1": {"z1S": Sz, "q1": Iq1, "p": Iq1p},
        "q2": {"z1C": e2 * hb * Sz, "b0": 2 * Sb, "q2": Iq2},
        "p": {"z1S": hb * Sz, "q1": Iq1p, "p": Ip},
    }
    C = {
        "b1C": {"b1C": -Mbd, "b1S": 2 * Ib, "z1C": Mzd, "q2": e2 * (2 * Ib + hb * Mmu), "p": Mbd},
        "b1S": {"b1C": -2 * Ib, "b1S": -Mbd, "z1S": Mzd, "q1": Mmu, "q2": -e2 * Mbd, "p": 2 * Ib + hb * Mmu},
        "z1C": {"b1C": -Qbd, "z1C": Qzd, "z1S": 2 * Iz, "q2": e2 * hb * Qmu, "p": Qbd},
        "z1S": {"b1S": -Qbd, "z1C": -2 * Iz, "z1S": Qzd, "q1": Qmu, "q2": -e2 * Qbd, "p": hb * Qmu},
        "b0": {"b0": -Mbd, "z0": Mzd, "q1": e1 * Mzd, "q2": -Ml},
        "z0": {"b0": -Qbd, "z0": Qzd + cz, "q1": e1 * Qzd, "q2": -Ql},
        "q1": {"b1S": -Ql, "z1S": Qmu, "z0": -2 * e1 * cz, "q1": Cq1 + Hmu, "q2": -e2 * Ql, "p": hb * Hmu},
        "q2": {"b1C": -e2 * hb * Ql, "z1C": e2 * hb * Qmu, "b0": -2 * Ml, "z0": 2 * Mmu, "q1": 2 * e1 * Mmu,
               "q2": Cq2 + e2**2 * hb**2 * Hmu - 2 * Tl, "p": e2 * hb * Ql},
        "p": {"b1S": -hb * Ql, "z1S": hb * Qmu, "q1": hb * Hmu, "q2": -e2 * hb * Ql, "p": Cp + hb**2 * Hmu},
    }
    K = {
        "b1C": {"b1C": kb + Kf * Mth, "b1S": -Mbd, "z1S": Mzd, "q2": -e2 * Vb * Mmu},
        "b1S": {"b1C": Mbd, "b1S": kb + Kf * Mth, "z1C": -Mzd, "p": -Vb * Mmu},
        "z1C": {"b1C": Kf * Qth, "b1S": -Qbd, "z1C": kz, "z1S": Qzd, "q2": -e2 * Vb * Qmu},
        "z1S": {"b1C": Qbd, "b1S": Kf * Qth, "z1C": -Qzd, "z1S": kz, "p": -Vb * Qmu},
        "b0": {"b0": Ib0 * p["nu_beta0"] ** 2},
        "z0": {"z0": kz0},
        "q1": {"b1C": Ql, "b1S": Kf * Hth, "z1C": -Qmu, "z0": -2 * e1 * kz0, "q1": kq1, "p": -Vb * Hmu},
        "q2": {"b1C": e2 * hb * Kf * Hth, "b1S": -e2 * (kb + hb * Ql), "z1S": e2 * hb * Qmu,
               "q2": kq2 - e2**2 * hb * Vb * Hmu},
        "p": {"b1C": kb + hb * Ql, "b1S": hb * Kf * Hth, "z1C": -hb * Qmu, "p": kp - hb * Vb * Hmu},
    }
    # fmt: on
    return {"M": M, "C": C, "K": K}


def _matrix(rows: Mapping[str, Mapping[str, object]]) -> ca.SX:
    A = ca.SX(len(DOFS), len(DOFS))
    for r, cols in rows.items():
        for c, value in cols.items():
            A[DOFS.index(r), DOFS.index(c)] = value
    return A


def _solve_mass(M: ca.SX, f: ca.SX) -> ca.SX:
    """``M^-1 f`` exactly, by the structure of M: the rotor block (rows and columns 0..5) is diagonal.

    With ``M = [[D, B], [E, W]]``: the Schur complement ``S = W - E D^-1 B`` (3 x 3, by its adjugate)
    gives the wing accelerations, ``D^-1 (f_r - B a_w)`` the rotor ones. No square roots and a third of
    the operations of ``ca.solve`` (symbolic QR), and about 1e-16 instead of 1e-14 on M^-1 K.
    """
    n = len(DOFS) - 3
    d, B, E, W = ca.diag(M[:n, :n]), M[:n, n:], M[n:, :n], M[n:, n:]
    DB, Df = B / ca.repmat(d, 1, 3), f[:n] / d
    S, rhs = W - ca.mtimes(E, DB), f[n:] - ca.mtimes(E, Df)
    r = [S[i, :].T for i in range(3)]
    adjugate = ca.horzcat(ca.cross(r[1], r[2]), ca.cross(r[2], r[0]), ca.cross(r[0], r[1]))
    wing = ca.mtimes(adjugate, rhs) / ca.dot(r[0], adjugate[:, 0])
    return ca.vertcat(Df - ca.mtimes(DB, wing), wing)


def _build(
    name: str,
    freeplay: Callable[[ca.SX, ca.SX, Mapping[str, ca.SX]], ca.SX] | None = None,
    freeplay_params: Mapping[str, float] | None = None,
    kind: str = "linear",
) -> Model:
    """The gimballed model; ``freeplay(p, 3.595 K_p, params)`` (if given) replaces the structural
    torsion moment ``3.595 K_p p``, with ``freeplay_params`` its parameters' datum values."""
    n, ip = len(DOFS), DOFS.index("p")

    def rhs(y: ca.SX, p: Mapping[str, ca.SX]) -> ca.SX:
        x, v = y[:n], y[n:]
        mats = {k: _matrix(rows) for k, rows in _entries(p, freeplay is not None).items()}
        force = ca.mtimes(mats["C"], v) + ca.mtimes(mats["K"], x)
        if freeplay is not None:  # R: the structural torsion moment, in the p row only
            force[ip] += freeplay(x[ip], WING_STIFFNESS["p"] * p["K_p"], p)
        return ca.vertcat(v, -_solve_mass(mats["M"], force))

    return Model(
        name=name,
        states=[*DOFS, *(f"{d}_dot" for d in DOFS)],
        params={**DATUM, **(freeplay_params or {})},
        rhs=rhs,
        description=f"9-DoF gimballed proprotor on a cantilever wing (Johnson), {kind}; {STATUS}",
        units=UNITS,
        mode_labels=mode_labels,
    )


def gimballed() -> Model:
    """The linear gimballed-hub model (time: rotor azimuth psi; eigenvalues per rev)."""
    return _build("gimballed")


def gimballed_freeplay() -> Model:
    """The gimballed model with arctangent freeplay in wing torsion; adds ``delta`` (rad), ``eps_ratio``."""

    def law(alpha, K, p):
        return atan_freeplay(alpha, K, p["delta"], p["eps_ratio"] * p["delta"])

    kind = "arctangent freeplay in wing torsion p (delta, eps_ratio)"
    return _build("gimballed-freeplay", law, FREEPLAY_DATUM, kind)


def gimballed_deadband() -> PiecewiseModel:
    """The gimballed model with a true (bilinear) freeplay in wing torsion ``p``, parameter ``delta``
    (rad): regions ``below``, ``inside``, ``above`` of
    :func:`~flutter_casadi.model.piecewise.deadband_model`."""

    def region(side: int) -> Model:
        def piece(alpha, K, p):
            return bilinear_freeplay_piece(alpha, K, p["delta"], side)

        datum, kind = {"delta": FREEPLAY_DATUM["delta"]}, "true freeplay in wing torsion p (delta)"
        return _build(f"gimballed-deadband-{DEADBAND_REGIONS[side]}", piece, datum, kind)

    description = "gimballed proprotor on a cantilever wing, true freeplay in wing torsion"
    return deadband_model("gimballed-deadband", region, "p", "delta", description)


@cache
def _mck_function() -> ca.Function:
    p = {name: ca.SX.sym(name) for name in DATUM}
    mats = [_matrix(_entries(p, False)[k]) for k in "MCK"]
    return ca.Function("mck", [ca.vertcat(*p.values())], mats)


def matrices(params: Mapping[str, float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numeric ``(M, C, K)`` of the linear model at the datum with ``params`` (extra names ignored)."""
    values = {**DATUM, **{k: v for k, v in (params or {}).items() if k in DATUM}}
    return tuple(np.array(m) for m in _mck_function()(list(values.values())))


_GROUPS = {"b1C": "beta", "b1S": "beta", "z1C": "zeta", "z1S": "zeta", "b0": "beta0"}


def mode_labels(
    eigenvalues: Sequence[complex], vectors: np.ndarray, params: Mapping[str, float] | None = None
) -> list[str]:
    """Names of the modes (columns of ``vectors``, state eigenvectors) after the spec's rule.

    Each mode is named after the DoF with the largest ``|X_i| sqrt(M_ii)``, with (b1C, b1S) counted as
    "beta" and (z1C, z1S) as "zeta"; b0 is "beta0", the others keep their name. Where one name is
    shared by two modes, "low" and "high" go by frequency ``Im s`` (more than two: numbered by frequency).
    """
    lam = np.asarray(eigenvalues)
    scale = np.sqrt(np.abs(np.diag(matrices(params)[0])))
    weights = np.abs(np.asarray(vectors)[: len(DOFS)]) * scale[:, None]
    base = [_GROUPS.get(d, d) for d in (DOFS[i] for i in np.argmax(weights, axis=0))]
    labels = list(base)
    for name in set(base):
        members = sorted((j for j, b in enumerate(base) if b == name), key=lambda j: abs(lam[j].imag))
        if len(members) > 1:
            tags = ("low", "high") if len(members) == 2 else [str(k + 1) for k in range(len(members))]
            for j, tag in zip(members, tags, strict=False):
                labels[j] = f"{name} {tag}"
    return labels
