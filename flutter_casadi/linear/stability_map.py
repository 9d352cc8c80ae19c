"""Stability maps in two parameters: a grid classified by the spectrum, and the boundaries themselves
traced as the located zeros of the Hopf and divergence test functions along every grid line.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from ..errors import InputError
from ..model.ode import Model
from .modes import XTOL, linearisation, parameter_values


def _hopf_test(lam: np.ndarray) -> tuple[float, complex | None]:
    """``h = prod_pairs Re(lambda) * prod_{real i<j} (lambda_i + lambda_j)``, as ``sign(h) * min|factor|``.

    Same sign and zeros as the bialternate-product test (the omitted factors are ``|.|^2 >= 0``);
    the magnitude is the factor nearest zero, so it cannot overflow. Also returns the pair
    (``Im > 0`` member) whose factor is the smallest, or None when a real pair (neutral saddle) is.
    """
    pairs, reals = lam[lam.imag > 0], lam[lam.imag == 0].real
    factors = [*pairs.real, *(a + b for a, b in combinations(reals, 2))]
    if not factors:
        return 1.0, None
    f = np.array(factors)
    i = int(np.argmin(np.abs(f)))
    return float(np.prod(np.sign(f)) * abs(f[i])), (complex(pairs[i]) if i < pairs.size else None)


def _divergence_test(lam: np.ndarray) -> float:
    """``det f_y = prod lambda``, as ``sign(det) * min|lambda|`` (continuous, same zeros and sign)."""
    return float(np.prod(np.sign(lam[lam.imag == 0].real)) * np.abs(lam).min())


def _classify(lam: np.ndarray) -> int:
    """0 stable, 1 a complex pair with ``Re > 0``, 2 a real eigenvalue ``> 0``, 3 both."""
    unstable = lam.real > 0
    return int(np.any(unstable & (lam.imag != 0))) + 2 * int(np.any(unstable & (lam.imag == 0)))


@dataclass
class Boundary:
    """One boundary curve: ``type`` 'hopf' or 'divergence', points ``x``, ``y`` in order, ``omega``
    (the Hopf frequency; 0 on divergence curves)."""

    type: str
    x: np.ndarray
    y: np.ndarray
    omega: np.ndarray


@dataclass
class StabilityMap:
    """``codes[i, j]`` classifies ``(x_values[j], y_values[i])`` (see :func:`_classify`);
    ``boundaries`` are the located Hopf and divergence curves."""

    x_param: str
    x_values: np.ndarray
    y_param: str
    y_values: np.ndarray
    codes: np.ndarray
    boundaries: list[Boundary]


def stability_map(
    model: Model,
    x_param: str,
    x_values: Sequence[float],
    y_param: str,
    y_values: Sequence[float],
    params: Mapping[str, float] | None = None,
    state=None,
) -> StabilityMap:
    """Grid classification and boundary curves in the (``x_param``, ``y_param``) plane.

    Along every grid line (both directions) each sign change of the Hopf test function ``h`` and
    of the divergence test ``det f_y`` is refined by brentq to 1e-12; a zero of ``h`` is kept only
    where its smallest factor is a complex pair (a genuine imaginary pair ``+-i omega``), not a
    neutral saddle. Points are joined into polylines cell by cell (marching squares: the points on
    the edges of one grid cell are paired nearest first).
    """
    for name in (x_param, y_param):
        model.check_param(name)
    if x_param == y_param:
        raise InputError(f"stability map needs two different parameters, got {x_param!r} twice")
    xs, ys = (
        parameter_values(x_values, f"map axis {x_param!r}"),
        parameter_values(y_values, f"map axis {y_param!r}"),
    )
    jac = linearisation(model, params, state)

    def spectrum(x: float, y: float) -> np.ndarray:
        return np.linalg.eigvals(jac(**{x_param: x, y_param: y}))

    lam = np.array([[spectrum(x, y) for x in xs] for y in ys])
    codes = np.array([[_classify(e) for e in row] for row in lam], dtype=int)
    boundaries = []
    for kind in ("hopf", "divergence"):
        g = np.array([[_TESTS[kind](e) for e in row] for row in lam])
        points = {}  # edge key -> (x, y, omega)
        for i, j, horizontal in _sign_changes(g):
            if horizontal:
                found = _zero_on_line(lambda t, y=ys[i]: spectrum(t, y), kind, xs[j], xs[j + 1])
                point = None if found is None else (found[0], ys[i], found[1])
            else:
                found = _zero_on_line(lambda t, x=xs[j]: spectrum(x, t), kind, ys[i], ys[i + 1])
                point = None if found is None else (xs[j], *found)
            if point is not None:
                points[("h" if horizontal else "v", i, j)] = point
        curves = _chain(points, xs, ys)
        boundaries += [Boundary(kind, *(np.array(c) for c in zip(*curve, strict=True))) for curve in curves]
    return StabilityMap(x_param, xs, y_param, ys, codes, boundaries)


_TESTS = {"hopf": lambda lam: _hopf_test(lam)[0], "divergence": _divergence_test}


def _zero_on_line(spectrum: Callable, kind: str, a: float, b: float) -> tuple[float, float] | None:
    """``(t, omega)`` of the brentq zero of the ``kind`` test on ``[a, b]``; None for a jump of the
    test function or (Hopf) a neutral saddle, where the vanishing factor is a real pair."""
    test = _TESTS[kind]
    from scipy.optimize import brentq  # here: scipy.optimize costs the command line 0.4 s to import

    t = brentq(lambda t: test(spectrum(t)), a, b, xtol=XTOL)
    lam = spectrum(t)
    if abs(test(lam)) > 1e-6 * (1 + np.abs(lam).max()):
        return None
    if kind == "divergence":
        return t, 0.0
    pair = _hopf_test(lam)[1]
    return None if pair is None else (t, pair.imag)


def _sign_changes(g: np.ndarray):
    """``(i, j, horizontal)`` for each grid edge whose ends differ in sign (zero counts as +)."""
    s = g >= 0
    for i, j in zip(*np.nonzero(s[:, :-1] != s[:, 1:]), strict=True):
        yield int(i), int(j), True
    for i, j in zip(*np.nonzero(s[:-1, :] != s[1:, :]), strict=True):
        yield int(i), int(j), False


def _chain(points: dict, xs: np.ndarray, ys: np.ndarray) -> list[list[tuple]]:
    """Join edge points into polylines: inside each cell pair the points on its edges nearest first."""
    dx = np.ptp(xs) / max(xs.size - 1, 1) or 1.0
    dy = np.ptp(ys) / max(ys.size - 1, 1) or 1.0
    nodes = list(points.items())
    index = {key: k for k, (key, _) in enumerate(nodes)}
    links: dict[int, list[int]] = {k: [] for k in range(len(nodes))}

    def dist(a: int, b: int) -> float:
        (_, p), (_, q) = nodes[a], nodes[b]
        return np.hypot((p[0] - q[0]) / dx, (p[1] - q[1]) / dy)

    for i in range(ys.size - 1):
        for j in range(xs.size - 1):
            edges = [("h", i, j), ("h", i + 1, j), ("v", i, j), ("v", i, j + 1)]
            free = [index[e] for e in edges if e in index]
            while len(free) >= 2:
                a, b = min(combinations(free, 2), key=lambda ab: dist(*ab))
                links[a].append(b)
                links[b].append(a)
                free = [k for k in free if k not in (a, b)]
    curves, done = [], set()
    for start in sorted(links, key=lambda k: len(links[k])):  # open ends first, then loops
        if start in done:
            continue
        path = [start]
        done.add(start)
        while nxt := [k for k in links[path[-1]] if k not in done]:
            path.append(nxt[0])
            done.add(nxt[0])
        if len(path) > 2 and start in links[path[-1]]:
            path.append(start)  # close the loop
        curves.append([nodes[k][1] for k in path])
    return curves
