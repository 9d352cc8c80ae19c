"""Bifurcation diagrams and phase planes in the paper's Table 3 style.

A diagram plots one value of every branch against one parameter: equilibrium branches as their
state, periodic branches as the maximum (thick) and minimum (thin) of the state over the orbit,
each split into stable (solid) and unstable (dashed/dotted) runs point by point, with the special
points marked and a legend of what is drawn.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from ..core.branch import Branch, SpecialPoint
from .style import (
    BRANCH_LINES,
    CURVE_LINES,
    DEADBAND_LINE,
    MARKERS,
    MIN_LINEWIDTH_FACTOR,
    NEUTRAL_SADDLE_LINE,
)

Scale = float | str | None

LEGEND_LABELS = {
    ("equilibrium", True): "stable equilibria",
    ("equilibrium", False): "unstable equilibria",
    ("periodic", True): "stable periodic",
    ("periodic", False): "unstable periodic",
    "HB": "Hopf",
    "BP": "branch point",
    "LP": "fold",
    "LPC": "fold of cycles",
    "HOM": "homoclinic",
    "NS": "torus",
    "PD": "period doubling",
    "BPC": "branch point of cycles",
    "R1": "1:1 resonance",
    "R2": "1:2 resonance",
    "R3": "1:3 resonance",
    "R4": "1:4 resonance",
    "UZ": "user point",
    "BT": "Bogdanov-Takens",
    "CP": "cusp",
    "GH": "generalised Hopf",
    "ZH": "zero-Hopf",
    "HH": "double Hopf",
    "LPNS": "fold-torus",
}
UNLABELLED_MARKERS = ("EP",)  # end points are not drawn: every branch has two
OTHER_MARKER = {"marker": "P", "color": "black", "markersize": 6}  # types Table 3 does not name
LEGEND_ROWS = 8  # a legend of more entries is set in two columns


def scale_factor(scale: Scale) -> float:
    """``"deg"`` -> 180/pi (radians shown in degrees), ``None`` -> 1, a number -> itself."""
    if scale is None:
        return 1.0
    if scale in ("deg", "degrees"):
        return 180.0 / np.pi
    if isinstance(scale, str):
        raise ValueError(f"unknown scale {scale!r} (use 'deg' or a number)")
    return float(scale)


def stability_runs(stable: np.ndarray, events: Collection[int] = ()) -> list[tuple[int, int, bool]]:
    """Maximal runs ``(first, last, stable)`` of equal stability; consecutive runs share a point.

    Undefined stability (-1) is drawn as unstable. The shared point keeps the line continuous where
    stability changes: the located special point there when one of the two is in ``events`` (the
    point indices of special points), else the first point of the new run.
    """
    flags = np.asarray(stable) == 1
    runs: list[tuple[int, int, bool]] = []
    start = 0
    for k in range(1, len(flags) + 1):
        if k == len(flags):
            runs.append((start, k - 1, bool(flags[k - 1])))
        elif flags[k] != flags[k - 1]:
            shared = k - 1 if (k - 1) in events and k not in events else k
            runs.append((start, shared, bool(flags[k - 1])))
            start = shared
    return [run for run in runs if run[1] > run[0] or len(flags) == 1]


def _family(kind: str) -> str:
    return kind if kind in ("periodic", "equilibrium") else "curve"


def _columns(branch: Branch, y: str) -> list[tuple[str, float]]:
    """The value columns to draw for ``y`` on this branch, each with its linewidth factor."""
    if y.startswith(("max_", "min_")) or branch.kind != "periodic":
        return [(y, 1.0)]
    return [(f"max_{y}", 1.0), (f"min_{y}", MIN_LINEWIDTH_FACTOR)]


def _special_y(sp: SpecialPoint, branch: Branch, y: str) -> list[float]:
    """The y value(s) of a special point: the state, or the cycle's max/min of that state."""
    names = list(branch.state_names)
    base = y[4:] if y.startswith(("max_", "min_")) else y
    if base in sp.params:
        return [sp.params[base]]
    if base not in names:
        return []
    i = names.index(base)
    if branch.kind == "periodic" and "max" in sp.data:
        pick = {"max_": ("max",), "min_": ("min",)}.get(y[:4], ("max", "min"))
        return [_per_state(sp.data[k], names, i) for k in pick]
    return [float(np.ravel(sp.state)[i])]


def _per_state(value, names: Sequence[str], i: int) -> float:
    return float(value[names[i]]) if isinstance(value, dict) else float(np.ravel(value)[i])


def plot_bifurcation(
    branches: Sequence[Branch],
    x: str,
    y: str,
    ax: Axes | None = None,
    scale: Scale = None,
    x_scale: Scale = None,
    deadband: float | None = None,
    legend: bool = True,
    special: Sequence[str] | None = None,
) -> Axes:
    """Draw ``y`` against parameter ``x`` for every branch, in Table 3 style.

    ``y`` is a state name (periodic branches then show ``max_y`` thick and ``min_y`` thin), a
    ``max_``/``min_`` name, or a parameter (two-parameter curves). ``scale``/``x_scale`` multiply
    the values shown (``"deg"`` for radians in degrees); ``deadband`` (in the unscaled units of
    ``y``) draws ``+-deadband`` as dash-dot lines. ``special`` limits the marked types (default:
    all but EP). Returns the axes.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        ax = plt.figure(figsize=(6, 4.5)).add_subplot()
    ys, xs = scale_factor(scale), scale_factor(x_scale)
    shown: dict[object, None] = {}
    for branch in branches:
        if branch.n_points == 0:
            continue
        family = _family(branch.kind)
        xv = branch.column(x) * xs
        stable = branch.stable
        events = {sp.index for sp in branch.special}
        if family == "curve":  # a two-parameter curve: one line, its type's style
            style = CURVE_LINES.get(branch.kind, CURVE_LINES["HB"])
            yv = branch.column(y) * ys
            if branch.kind == "HB":  # past a BT point the curve goes on as neutral saddles (kappa < 0)
                saddle = branch.column("kappa") < 0
                ax.plot(xv, np.where(saddle, np.nan, yv), **style)
                if saddle.any():
                    ax.plot(xv, np.where(saddle, yv, np.nan), **{**style, **NEUTRAL_SADDLE_LINE})
                    shown["neutral saddle"] = None
            else:
                ax.plot(xv, yv, **style)
            shown[("curve", branch.kind)] = None
        for name, width in _columns(branch, y) if family != "curve" else ():
            yv = branch.column(name) * ys
            for first, last, ok in stability_runs(stable, events):
                style = dict(BRANCH_LINES[(family, ok)])
                style["linewidth"] *= width
                ax.plot(xv[first : last + 1], yv[first : last + 1], **style)
                shown[(family, ok)] = None
        for sp in branch.special:
            if sp.type in UNLABELLED_MARKERS or (special is not None and sp.type not in special):
                continue
            if x not in sp.params:
                continue
            for yy in _special_y(sp, branch, y):
                ax.plot(
                    [sp.params[x] * xs],
                    [yy * ys],
                    linestyle="none",
                    zorder=5,
                    **MARKERS.get(sp.type, OTHER_MARKER),
                )
                shown[sp.type] = None
    if deadband is not None:
        for sign in (1, -1):
            ax.axhline(sign * deadband * ys, **DEADBAND_LINE)
        shown["deadband"] = None
    if legend and shown:
        order = [*LEGEND_LABELS, "neutral saddle", "deadband"]
        keys = sorted(shown, key=lambda key: order.index(key) if key in order else len(order))
        earlier = dict(zip(*reversed(ax.get_legend_handles_labels()), strict=True))  # drawn beneath
        handles = [*earlier.values(), *(_legend_handle(key) for key in keys)]
        many = len(handles) > LEGEND_ROWS  # two narrow columns rather than one tall one
        size, columns = ("x-small", 2) if many else ("small", 1)
        ax.legend(handles=handles, fontsize=size, ncols=columns, loc="best")
    ax.set_xlabel(_label(x, x_scale))
    ax.set_ylabel(_label(y, scale))
    return ax


def _legend_handle(key) -> Line2D:
    if key == "neutral saddle":
        return Line2D([], [], label="neutral saddles", **{**CURVE_LINES["HB"], **NEUTRAL_SADDLE_LINE})
    if isinstance(key, tuple) and key[0] == "curve":
        return Line2D(
            [],
            [],
            label=f"{LEGEND_LABELS.get(key[1], key[1])} curve",
            **CURVE_LINES.get(key[1], CURVE_LINES["HB"]),
        )
    if key == "deadband":
        return Line2D([], [], label="deadband", **DEADBAND_LINE)
    if isinstance(key, tuple):
        return Line2D([], [], label=LEGEND_LABELS[key], **BRANCH_LINES[key])
    return Line2D(
        [], [], linestyle="none", label=LEGEND_LABELS.get(key, key), **MARKERS.get(key, OTHER_MARKER)
    )


def _label(name: str, scale: Scale) -> str:
    unit = " (deg)" if scale in ("deg", "degrees") else ""
    return f"{name}{unit}"


def plot_orbit(
    t: np.ndarray,
    y: np.ndarray,
    i: int,
    j: int,
    ax: Axes | None = None,
    stable: bool | None = True,
    scale: Scale = None,
    names: Sequence[str] | None = None,
    kind: str = "periodic",
    **style,
) -> Axes:
    """Phase plane: state ``j`` against state ``i`` of a trajectory ``y`` (``len(t)`` x n states).

    A periodic orbit is drawn in its branch colours (``stable`` picks solid blue or dotted red);
    ``kind="trajectory"`` draws a time simulation as a thin black line starting at a dot. ``names``
    labels the axes; ``style`` overrides line properties.
    """
    import matplotlib.pyplot as plt

    y = np.asarray(y, dtype=float)
    if y.ndim != 2 or y.shape[0] != len(t):
        raise ValueError(f"y must have shape (len(t), n), got {y.shape} for {len(t)} times")
    if ax is None:
        ax = plt.figure(figsize=(5, 4.5)).add_subplot()
    k = scale_factor(scale)
    if kind == "trajectory":
        line = {"color": "black", "linewidth": 0.6, **style}
        ax.plot(y[0, i] * k, y[0, j] * k, "o", color=line["color"], markersize=3)
    else:
        line = {**BRANCH_LINES[("periodic", bool(stable))], **style}
    ax.plot(y[:, i] * k, y[:, j] * k, **line)
    if names is not None:
        ax.set_xlabel(_label(names[i], scale))
        ax.set_ylabel(_label(names[j], scale))
    return ax
