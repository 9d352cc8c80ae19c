"""Parameter sweeps of the modes (root loci): each mode tracked across the values by eigenvector
similarity and eigenvalue proximity (a Hungarian assignment), so that modes keep their identity where
frequencies cross; crossings of the imaginary axis located to ``XTOL``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..model.ode import Model
from .modes import XTOL, FrequencyDamping, Modes, dof_indices, linearisation, mode_spectrum, parameter_values


def _match_cost(lam_ref, vec_ref, lam_new, vec_new) -> np.ndarray:
    """Cost ``(1 - |<v_i, w_j>|) + |lambda_i - mu_j| / (|lambda_i| + |mu_j| + S/10)`` of pairing i, j.

    Unit vectors; ``S = max |lambda|``, so that the distance is relative for large eigenvalues and
    absolute (on the spectrum's scale) near zero, where a relative distance means nothing.
    """
    a = vec_ref / np.linalg.norm(vec_ref, axis=0)
    b = vec_new / np.linalg.norm(vec_new, axis=0)
    similarity = np.abs(a.conj().T @ b)
    gap = np.abs(lam_ref[:, None] - lam_new[None, :])
    S = max(np.abs(lam_new).max(), np.abs(lam_ref).max(), 1e-300)
    scale = np.abs(lam_ref)[:, None] + np.abs(lam_new)[None, :] + S / 10
    return (1 - similarity) + gap / scale


@dataclass
class Crossing:
    """A located crossing of the imaginary axis by a tracked eigenvalue.

    ``type`` is 'hopf' (a complex pair, ``omega = |Im lambda|``) or 'divergence' (a real
    eigenvalue through zero, ``omega = 0``); ``direction`` is +1 when ``Re lambda`` grows with the
    parameter (the mode loses stability as the parameter increases), -1 otherwise.
    """

    param: str
    value: float
    type: str
    omega: float
    mode: str
    eigenvalue: complex
    direction: int


@dataclass
class Sweep(FrequencyDamping):
    """Tracked spectrum over a one-parameter sweep.

    ``eigenvalues[:, j]`` (m, n) is mode ``mode_names[j]`` followed across ``values``; with
    ``include_conjugates=False`` one member of each conjugate pair at the first value (``Im >= 0``)
    is kept. ``all_eigenvalues`` and ``all_vectors`` hold every tracked column; ``columns`` says
    which of them are shown.
    """

    param: str
    values: np.ndarray
    eigenvalues: np.ndarray
    mode_names: list[str]
    all_eigenvalues: np.ndarray
    all_vectors: np.ndarray
    columns: np.ndarray
    _jac: Callable = field(repr=False)
    state_names: tuple[str, ...] = ()

    def mode_at(self, name: str, value: float) -> Modes:
        """The tracked mode ``name`` at the sweep value nearest ``value`` (names follow continuity)."""
        if name not in self.mode_names:
            raise InputError(f"no mode {name!r} in the sweep (modes: {', '.join(self.mode_names)})")
        k = int(np.argmin(np.abs(self.values - value)))
        j = int(self.columns[self.mode_names.index(name)])
        return Modes(self.all_eigenvalues[k, j : j + 1], self.all_vectors[k][:, j : j + 1], self.state_names)

    def crossings(self) -> list[Crossing]:
        """Parameter values where a tracked ``Re lambda`` changes sign, refined by brentq to 1e-12.

        Every tracked column is searched (so a dropped conjugate that turns real is not missed);
        the two members of a pair crossing together are reported once. Two crossings of one mode
        within one step cancel and are missed: sweep finely enough to separate them.
        """
        lam, out = self.all_eigenvalues, []
        names = dict(zip(self.columns, self.mode_names, strict=True))
        dropped = [j for j in range(lam.shape[1]) if j not in names]
        for j in [*self.columns, *dropped]:  # a pair crossing together is reported by its shown member
            re = lam[:, j].real
            for k in np.flatnonzero((re[:-1] >= 0) != (re[1:] >= 0)):
                c = self._locate(j, k, names.get(j, "conjugate of a shown mode"))
                if c is not None and not any(_same_crossing(c, o) for o in out):
                    out.append(c)
        return sorted(out, key=lambda c: c.value)

    def _locate(self, j: int, k: int, name: str) -> Crossing | None:
        """brentq on ``Re`` of column ``j``'s eigenvalue between values ``k`` and ``k+1``.

        At each trial parameter the tracked eigenvalue is the one nearest the linear interpolation
        between the closest evaluated parameters on either side, so the tracking refines with the
        bracket (a straight guess across the whole step fails where a real pair merges).
        """
        a, b = self.values[k], self.values[k + 1]
        seen = {a: self.all_eigenvalues[k, j], b: self.all_eigenvalues[k + 1, j]}

        def tracked(p: float) -> complex:
            if p in seen:
                return seen[p]
            lo, hi = max(q for q in seen if q < p), min(q for q in seen if q > p)
            guess = seen[lo] + (seen[hi] - seen[lo]) * (p - lo) / (hi - lo)
            lam = np.linalg.eigvals(self._jac(**{self.param: p}))
            seen[p] = lam[np.argmin(np.abs(lam - guess))]
            return seen[p]

        from scipy.optimize import brentq  # here: scipy.optimize costs the command line 0.4 s to import

        root = brentq(lambda p: tracked(p).real, a, b, xtol=XTOL, rtol=4 * np.finfo(float).eps)
        lam = tracked(root)
        if abs(lam.real) > 1e-6 * (1 + abs(lam)):  # a jump of the tracking, not a crossing
            return None
        hopf = abs(lam.imag) > 1e-8 * (1 + abs(lam))
        kind, omega = ("hopf", abs(lam.imag)) if hopf else ("divergence", 0.0)
        direction = int(np.sign(seen[b].real - seen[a].real))
        return Crossing(self.param, float(root), kind, float(omega), name, complex(lam), direction)


def _same_crossing(c: Crossing, o: Crossing) -> bool:
    return (
        c.type == o.type
        and abs(c.value - o.value) <= 1e3 * XTOL * (1 + abs(c.value))
        and (abs(c.omega - o.omega) <= 1e-6 * (1 + c.omega))
    )


def sweep(
    model: Model,
    param: str,
    values: Sequence[float],
    params: Mapping[str, float] | None = None,
    state=None,
    include_conjugates: bool = False,
) -> Sweep:
    """Spectrum of ``f_y(y*, p)`` for ``p[param]`` over ``values``, each mode tracked.

    Step ``k -> k+1`` assigns the new eigenpairs to the old ones by the Hungarian method minimising
    the cost of :func:`_match_cost` between the new eigenpairs and the predicted ones (the linear
    extrapolation of the last two steps). Modes are named by the model's ``mode_labels`` at the first
    value, or else after their dominant displacement DoF (repeats numbered ``theta``, ``theta 2``).
    """
    from scipy import optimize  # here: scipy.optimize costs the command line 0.4 s to import

    model.check_param(param)
    v = parameter_values(values, f"sweep of {param!r}")
    jac, dofs = linearisation(model, params, state), dof_indices(model.states)
    n = model.n_states
    lam = np.empty((v.size, n), complex)
    vec = np.empty((v.size, n, n), complex)
    for k, p in enumerate(v):
        mu, w = mode_spectrum(jac(**{param: p}), dofs)
        if k > 0:
            pred = lam[k - 1] if k == 1 else 2 * lam[k - 1] - lam[k - 2]
            _, perm = optimize.linear_sum_assignment(_match_cost(pred, vec[k - 1], mu, w))
            mu, w = mu[perm], w[:, perm]
        lam[k], vec[k] = mu, w
    first = Modes(lam[0], vec[0], tuple(model.states))
    cols = np.array([j for j in range(n) if include_conjugates or lam[0, j].imag >= 0], dtype=int)
    if model.mode_labels is not None:
        at_first = {**(params or {}), param: float(v[0])}
        names = list(model.mode_labels(lam[0, cols], vec[0][:, cols], at_first))
    else:
        names, seen = [], {}
        for j in cols:
            dof = first.dominant(j)
            seen[dof] = seen.get(dof, 0) + 1
            names.append(dof if seen[dof] == 1 else f"{dof} {seen[dof]}")
    return Sweep(param, v, lam[:, cols], names, lam, vec, cols, jac, tuple(model.states))
