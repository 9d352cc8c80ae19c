"""The basic 2-DoF propeller whirl flutter model (Reed, as given by Bielawa; paper section 2.1).

States ``Y = [theta, psi, theta_dot, psi_dot]`` (rad, rad/s): nacelle pitch and yaw of a rigid
N-bladed rotor of radius R spinning at Omega on a pivoted shaft of length a R::

    I_n theta'' + C_theta theta' - I_x Omega psi' + K_theta theta = M_theta
    I_n psi''   + I_x Omega theta' + C_psi psi'   + K_psi psi     = M_psi

    M_theta = q [ -(A3 + a^2 A1') theta'/Omega - A2' psi   + a A1' theta ]
    M_psi   = q [ -(A3 + a^2 A1') psi'/Omega   + A2' theta + a A1' psi   ]

with ``q = (N/2) K_a R``, ``K_a = rho cl_alpha R^4 Omega^2 / 2`` and the quasi-steady blade
integrals of :func:`aerodynamic_integrals`. The freeplay variant replaces ``K_theta theta`` by the
arctangent deadband of paper Eq. 13 (:func:`flutter_casadi.model.stiffness.atan_freeplay`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import casadi as ca
import numpy as np

from ..ode import Model, second_order
from ..piecewise import DEADBAND_REGIONS, PiecewiseModel, deadband_model
from ..stiffness import atan_freeplay, bilinear_freeplay_piece

DATUM = {
    "R": 0.152,
    "Omega": 40.0,
    "V": 6.7,
    "a": 0.25,
    "N": 4.0,
    "c": 0.026,
    "I_x": 0.000103,
    "I_n": 0.000178,
    "C_theta": 0.001,
    "K_theta": 0.4,
    "C_psi": 0.001,
    "K_psi": 0.4,
    "rho": 1.225,
    "cl_alpha": 2 * np.pi,
}
Freeplay = Callable[[ca.SX, ca.SX, Mapping[str, ca.SX]], ca.SX]  # (alpha, K, p) -> moment
FREEPLAY_DATUM = {"delta": np.deg2rad(0.1), "eps_ratio": 1e-4}

UNITS = {
    "theta": "rad", "psi": "rad", "theta_dot": "rad/s", "psi_dot": "rad/s",
    "R": "m", "Omega": "rad/s", "V": "m/s", "a": "-", "N": "-", "c": "m",
    "I_x": "kg m^2", "I_n": "kg m^2", "C_theta": "N m s/rad", "K_theta": "N m/rad",
    "C_psi": "N m s/rad", "K_psi": "N m/rad", "rho": "kg/m^3", "cl_alpha": "1/rad",
    "delta": "rad", "eps_ratio": "-",
}  # fmt: skip


def aerodynamic_integrals(p: Mapping) -> dict:
    """Exact blade integrals for constant chord c, with ``mu = V/(Omega R)`` and ``S = sqrt(1 + mu^2)``.

    ``A1  = int_0^1 (c/R) mu^2 / sqrt(mu^2 + eta^2) = (c/R) mu^2 asinh(1/mu)``;
    ``A1' = mu A1``;
    ``A2' = int_0^1 (c/R) mu^2 eta^2 / sqrt(mu^2 + eta^2) = (c/R) mu^2 (S - mu^2 asinh(1/mu)) / 2``;
    ``A3  = int_0^1 (c/R) eta^4 / sqrt(mu^2 + eta^2) = (c/R) [(1/4 - 3 mu^2/8) S + (3/8) mu^4 asinh(1/mu)]``;
    ``q = (N/2) K_a R`` with ``K_a = rho cl_alpha R^4 Omega^2 / 2``. Works on SX or floats.
    """
    lib = ca if any(isinstance(v, ca.SX) for v in p.values()) else np
    mu = p["V"] / (p["Omega"] * p["R"])
    chord = p["c"] / p["R"]
    ash = lib.arcsinh(1 / mu)
    S = lib.sqrt(1 + mu**2)
    A1 = chord * mu**2 * ash
    return {
        "mu": mu,
        "A1": A1,
        "A1p": mu * A1,
        "A2p": chord * mu**2 * (S - mu**2 * ash) / 2,
        "A3": chord * ((0.25 - 3 * mu**2 / 8) * S + 3 * mu**4 * ash / 8),
        "q": p["N"] / 2 * (0.5 * p["rho"] * p["cl_alpha"] * p["R"] ** 4 * p["Omega"] ** 2) * p["R"],
    }


def whirl_labels(eigenvalues, vectors, params=None) -> list[str]:
    """``FW``/``BW`` (forward/backward whirl) per mode, ``div`` for a real mode.

    For ``lambda = i omega`` (``omega > 0``) the whirl is forward, in the rotor's sense, where yaw
    leads pitch by a quarter period: ``Im(psi / theta) > 0`` (the gyroscopic nutation mode is).
    """
    labels = []
    for lam, v in zip(np.asarray(eigenvalues), np.asarray(vectors).T, strict=True):
        if abs(lam.imag) < 1e-12 * (1 + abs(lam)):
            labels.append("div")
            continue
        ratio = v[1] / v[0] if abs(v[0]) > 0 else 1j * np.inf
        labels.append("FW" if np.sign(ratio.imag) * np.sign(lam.imag) > 0 else "BW")
    return [
        f"{name} {labels[:k].count(name) + 1}" if labels.count(name) > 1 else name
        for k, name in enumerate(labels)
    ]


def _build(
    name: str,
    damping_integral: str,
    freeplay: Freeplay | None = None,
    freeplay_params: Mapping[str, float] | None = None,
    kind: str = "linear",
) -> Model:
    """The basic model; ``freeplay(theta, K_theta, p)`` (if given) replaces ``K_theta theta`` and
    ``freeplay_params`` are its parameters' datum values."""
    if damping_integral not in ("paper", "textbook"):
        raise ValueError("damping_integral must be 'paper' (A1') or 'textbook' (A1)")

    def aero_damping(p):
        c = aerodynamic_integrals(p)
        a1 = c["A1p"] if damping_integral == "paper" else c["A1"]
        return c["q"] * (c["A3"] + p["a"] ** 2 * a1) / p["Omega"]

    def mass(p):
        return ca.diag(ca.vertcat(p["I_n"], p["I_n"]))

    def damping(p):
        gyro = p["I_x"] * p["Omega"]
        d = aero_damping(p)
        return ca.vertcat(ca.horzcat(p["C_theta"] + d, -gyro), ca.horzcat(gyro, p["C_psi"] + d))

    def stiffness(p):
        c = aerodynamic_integrals(p)
        q, a = c["q"], p["a"]
        k_theta = 0 if freeplay is not None else p["K_theta"]
        return ca.vertcat(
            ca.horzcat(k_theta - q * a * c["A1p"], q * c["A2p"]),
            ca.horzcat(-q * c["A2p"], p["K_psi"] - q * a * c["A1p"]),
        )

    def restoring(x, v, p):
        return ca.vertcat(freeplay(x[0], p["K_theta"], p), 0)

    params = {**DATUM, **(freeplay_params or {})}
    return second_order(
        name,
        ["theta", "psi"],
        params,
        mass,
        damping,
        stiffness,
        restoring if freeplay is not None else None,
        description=f"2-DoF propeller whirl flutter (Reed/Bielawa), {kind}",
        units=UNITS,
        mode_labels=whirl_labels,
    )


def basic(damping_integral: str = "paper") -> Model:
    """The linear basic model. ``damping_integral='textbook'`` uses A1 instead of A1' in the damping."""
    return _build("basic", damping_integral)


def basic_freeplay(damping_integral: str = "paper") -> Model:
    """The basic model with arctangent freeplay in pitch: parameters ``delta`` (rad), ``eps_ratio``."""
    kind = "arctangent freeplay in pitch (delta, eps_ratio)"
    return _build("basic-freeplay", damping_integral, atan_pitch_freeplay, FREEPLAY_DATUM, kind)


def atan_pitch_freeplay(theta: ca.SX, K: ca.SX, p: Mapping[str, ca.SX]) -> ca.SX:
    """Paper Eq. 13 on pitch: ``atan_freeplay(theta, K, delta, eps_ratio delta)``."""
    return atan_freeplay(theta, K, p["delta"], p["eps_ratio"] * p["delta"])


def basic_deadband(damping_integral: str = "paper") -> PiecewiseModel:
    """The basic model with a true (bilinear) freeplay in pitch, parameter ``delta`` (rad): regions
    ``below``, ``inside``, ``above`` of :func:`~flutter_casadi.model.piecewise.deadband_model`."""

    def region(side: int) -> Model:
        def piece(theta, K, p):
            return bilinear_freeplay_piece(theta, K, p["delta"], side)

        datum, kind = {"delta": FREEPLAY_DATUM["delta"]}, "true freeplay in pitch (delta)"
        return _build(f"basic-deadband-{DEADBAND_REGIONS[side]}", damping_integral, piece, datum, kind)

    return deadband_model(
        "basic-deadband", region, "theta", "delta", "2-DoF propeller whirl flutter, true freeplay in pitch"
    )
