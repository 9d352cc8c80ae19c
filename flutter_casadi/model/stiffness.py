"""Restoring-moment laws M(alpha) for one stiffness term, as SX (or numeric) expressions.

Each law replaces a linear term ``K alpha`` of a model's stiffness matrix. All are odd in ``alpha``.
They accept CasADi SX or numpy arguments alike.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = [
    "linear",
    "atan_freeplay",
    "bilinear_freeplay",
    "bilinear_freeplay_piece",
    "polynomial",
    "atan_freeplay_slope_at_zero",
]


def _lib(*args):
    return ca if any(isinstance(a, (ca.SX, ca.MX, ca.DM)) for a in args) else np


def linear(alpha, K):
    """``M = K alpha``."""
    return K * alpha


def atan_freeplay(alpha, K, delta, eps):
    """Smooth arctangent deadband (paper Eq. 13).

    ``M = (K/pi) [ (alpha + d)(pi/2 + atan(-(alpha + d)/e)) + (alpha - d)(pi/2 + atan((alpha - d)/e)) ]``

    with ``d = delta`` the deadband half-width and ``e = eps`` the edge sharpness (``e = (e/d) d``).
    ``M -> K (alpha - d sign(alpha))`` outside the deadband, ``-> 0`` inside, as ``e -> 0``.

    Evaluated as ``(K/pi) [ (alpha + d) atan2(e, alpha + d) + (alpha - d) atan2(e, d - alpha) ]``, the
    same function for ``e > 0`` (``pi/2 - atan(x/e) = atan2(e, x)``), which avoids the cancellation of
    ``pi/2`` against ``atan`` inside the deadband, where both terms are ``O(e/d)``.
    """
    lib = _lib(alpha, K, delta, eps)
    return (K / np.pi) * (
        (alpha + delta) * lib.arctan2(eps, alpha + delta) + (alpha - delta) * lib.arctan2(eps, delta - alpha)
    )


def atan_freeplay_slope_at_zero(K, eps_ratio):
    """``M'(0) = K sigma(r)``, ``sigma(r) = (2/pi)(atan r - r/(1 + r^2))`` with ``r = e/d``.

    Closed form of the derivative of :func:`atan_freeplay` at ``alpha = 0``; about
    ``(4/(3 pi)) K r^3`` for small ``r``.
    """
    lib = _lib(K, eps_ratio)
    r = eps_ratio
    return K * (2 / np.pi) * (lib.arctan(r) - r / (1 + r**2))


def bilinear_freeplay(alpha, K, delta):
    """True (sharp) freeplay: ``M = 0`` for ``|alpha| <= d``, ``K (alpha - d sign(alpha))`` outside.

    Not differentiable at ``|alpha| = d``: continuation across the edge needs event handling that
    smooth laws do not; prefer :func:`atan_freeplay` for bifurcation analysis.
    """
    lib = _lib(alpha, K, delta)
    if lib is ca:
        return ca.if_else(
            alpha > delta, K * (alpha - delta), ca.if_else(alpha < -delta, K * (alpha + delta), 0 * alpha)
        )
    return np.where(np.abs(alpha) <= delta, 0.0, K * (alpha - delta * np.sign(alpha)))


def bilinear_freeplay_piece(alpha, K, delta, side: int):
    """One affine piece of :func:`bilinear_freeplay`: ``K (alpha - side d)`` for ``side = +1``
    (``alpha >= d``) or ``-1`` (``alpha <= -d``), ``0`` for ``side = 0`` (inside the deadband).

    The region vector fields of a piecewise-smooth model (:mod:`flutter_casadi.model.piecewise`)
    are built from these, each smooth (affine) on its own.
    """
    if side not in (-1, 0, 1):
        raise ValueError("side must be -1 (below the deadband), 0 (inside) or +1 (above)")
    return K * (alpha - side * delta) if side else 0 * alpha


def polynomial(alpha, coefficients):
    """``M = sum_k c_k alpha^k`` for ``coefficients = [c_1, c_2, ...]`` (e.g. ``[K, 0, K3]`` is cubic)."""
    total = 0 * alpha
    for k, c in enumerate(coefficients, start=1):
        total = total + c * alpha**k
    return total
