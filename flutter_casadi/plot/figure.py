"""A study's figure: its panels laid out on a grid, each drawn by the plot its panel names.

A panel (a checked ``[[panel]]`` table of a problem file) names its analyses and its plot; this
module maps plot names to the drawing functions of :mod:`.branches`, :mod:`.profile` and
:mod:`.linear` and :mod:`.motions`, and applies the panel's title and axis limits.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.gridspec import SubplotSpec

from .branches import plot_bifurcation, plot_orbit, scale_factor
from .linear import (
    plot_damping,
    plot_frequency_damping,
    plot_mode_shape,
    plot_root_locus,
    plot_stability_map,
    plot_unstable_region,
)
from .motions import plot_motions
from .profile import plot_freeplay_profile, plot_slope_at_zero
from .unsafe import plot_unsafe_region

Draw = Callable[[Figure, SubplotSpec, Mapping[str, Any], Sequence[Any], Sequence[Any]], list[Axes]]


def _one(fig: Figure, spec: SubplotSpec) -> Axes:
    return fig.add_subplot(spec)


def _profile(fig, spec, panel, analyses, results) -> list[Axes]:
    o = analyses[0].options
    ax = _one(fig, spec)
    if o["quantity"] == "slope-at-zero":
        plot_slope_at_zero(K=o["K"], ratio_range=o["ratio_range"], ax=ax)
        return [ax]
    plot_freeplay_profile(K=o["K"], d=o["d"], e_values=o["e"], alpha_range=o["range"], ax=ax)
    return [ax]


def _bifurcation(fig, spec, panel, analyses, results) -> list[Axes]:
    ax = _one(fig, spec)
    for analysis, result in zip(analyses, results, strict=True):
        if analysis.kind == "map":  # the linearly unstable region, grey, under the curves
            plot_unstable_region(result, ax=ax)
        if analysis.kind == "unsafe":  # the unsafe region shaded, its boundaries, under the curves
            plot_unsafe_region(result, ax=ax, x_scale=scale_factor(panel["x_scale"]))
    drawn = [(a, r) for a, r in zip(analyses, results, strict=True) if a.kind not in ("map", "unsafe")]
    branches = [b for _, result in drawn for b in result]
    branches += [b for a, r in zip(analyses, results, strict=True) if a.kind == "unsafe" for b in r.curves]
    first = drawn[0][0] if drawn else analyses[0]
    if first.kind == "map":
        x_default, y_default = first.options["x"], first.options["y"]
    elif first.kind == "unsafe":
        x_default, y_default = results[0].param, results[0].second
    elif first.kind == "curve":  # two-parameter curves: the first parameter against the second
        x_default, y_default = branches[0].parameters if branches else ("", "")
    else:
        x_default = first.options["param"]
        y_default = branches[0].state_names[0] if branches else ""
    x, y = panel["x"] or x_default, panel["y"] or y_default
    plot_bifurcation(
        branches, x, y, ax=ax, scale=panel["scale"], x_scale=panel["x_scale"], deadband=panel["deadband"]
    )
    return [ax]


def _two_rows(fig: Figure, spec: SubplotSpec) -> tuple[Axes, Axes]:
    """Two axes one above the other in the panel's cell, sharing x (labelled at the bottom)."""
    inner = spec.subgridspec(2, 1, hspace=0.08)
    top = fig.add_subplot(inner[0])
    bottom = fig.add_subplot(inner[1], sharex=top)
    top.tick_params(labelbottom=False)
    return top, bottom


def _frequency_damping(fig, spec, panel, analyses, results) -> list[Axes]:
    top, bottom = _two_rows(fig, spec)
    plot_frequency_damping(
        results[0],
        axes=(top, bottom),
        unit_scale=scale_factor(panel["x_scale"]),
        select=panel["modes"],
        frequency=panel["frequency"],
        x_label=panel["x_label"],
        frequency_unit=panel["frequency_unit"],
    )
    return [top, bottom]


def _single(draw: Callable[..., Any]) -> Draw:
    def panel_draw(fig, spec, panel, analyses, results) -> list[Axes]:
        ax = _one(fig, spec)
        draw(results[0], ax=ax)
        return [ax]

    return panel_draw


def _mode_shape(fig, spec, panel, analyses, results) -> list[Axes]:
    """A mode of a modes analysis (by index), or a tracked mode of a sweep (by name, ``at`` a value)."""
    ax = _one(fig, spec)
    result, mode = results[0], panel["mode"]
    if analyses[0].kind == "sweep":
        at = panel["at"] if panel["at"] is not None else result.values[0]
        modes = result.mode_at(mode if isinstance(mode, str) else result.mode_names[mode], at)
        plot_mode_shape(modes, 0, ax=ax)
        ax.set_title(f"{mode} at {result.param} = {at:g}: " + ax.get_title(), fontsize="small")
    else:
        plot_mode_shape(result, mode if isinstance(mode, int) else 0, ax=ax)
    return [ax]


def _time_history(fig, spec, panel, analyses, results) -> list[Axes]:
    ax = _one(fig, spec)
    names = analyses[0].options["state_names"]
    y = panel["y"] or names[0]
    k = scale_factor(panel["scale"])
    for analysis, trajectory in zip(analyses, results, strict=True):
        ax.plot(trajectory.t, trajectory.y[:, names.index(y)] * k, linewidth=0.7, label=analysis.id)
    ax.set_xlabel("t")
    ax.set_ylabel(f"{y} (deg)" if panel["scale"] == "deg" else y)
    if len(results) > 1:
        ax.legend(fontsize="small")
    return [ax]


def _motion_note(ax: Axes, results: Sequence[Any]) -> None:
    """The motion's type and largest Lyapunov exponent of a simulation (if computed), in a corner."""
    derived = results[0].derived if len(results) == 1 else {}
    motion, estimate = derived.get("motion"), derived.get("lyapunov")
    text = [motion.kind] if motion is not None else []
    if estimate is not None:
        text.append(f"$\\lambda_1$ = {estimate.exponent:.2g} (res. {estimate.resolution:.1g})")
    if text:
        ax.text(0.02, 0.98, "\n".join(text), transform=ax.transAxes, va="top", fontsize="small",
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})  # fmt: skip


def _phase_plane(fig, spec, panel, analyses, results) -> list[Axes]:
    ax = _one(fig, spec)
    names = analyses[0].options["state_names"]
    i, j = names.index(panel["x"] or names[0]), names.index(panel["y"] or names[1])
    for trajectory in results:
        plot_orbit(
            trajectory.t, trajectory.y, i, j, ax=ax, scale=panel["scale"], names=names, kind="trajectory"
        )
    _motion_note(ax, results)
    return [ax]


def _orbits(fig, spec, panel, analyses, results) -> list[Axes]:
    """Phase plane of the cycles at the periodic special points of ``panel["special"]`` types."""
    from ..periodic import orbit_samples

    ax = _one(fig, spec)
    branches = [b for result in results for b in result if b.kind == "periodic"]
    names = branches[0].state_names if branches else []
    x, y = panel["x"] or names[0], panel["y"] or names[1]
    for b in branches:
        for sp in b.special:
            if sp.type in panel["special"]:
                t, orbit = orbit_samples(b.points[sp.index], len(names))
                stable = sp.data.get("stable")
                plot_orbit(
                    t,
                    orbit,
                    names.index(x),
                    names.index(y),
                    ax=ax,
                    stable=stable,
                    scale=panel["scale"],
                    names=names,
                )
    return [ax]


def _poincare(fig, spec, panel, analyses, results) -> list[Axes]:
    ax = _one(fig, spec)
    names = analyses[0].options["state_names"]
    i, j = names.index(panel["x"] or names[0]), names.index(panel["y"] or names[1])
    k = scale_factor(panel["scale"])
    crossings = results[0].y_cross
    ax.plot(crossings[:, i] * k, crossings[:, j] * k, ".", markersize=1.5, color="black")
    for values, set_lim in ((crossings[:, i] * k, ax.set_xlim), (crossings[:, j] * k, ax.set_ylim)):
        lo, hi = (float(values.min()), float(values.max())) if values.size else (0.0, 0.0)
        middle, reach = 0.5 * (lo + hi), max(abs(lo), abs(hi), 1e-12)
        if hi - lo < 1e-4 * reach:  # one point (a periodic motion): a window of +-5 % around it
            set_lim(middle - 0.05 * reach, middle + 0.05 * reach)
    ax.set_xlabel(names[i] + (" (deg)" if panel["scale"] == "deg" else ""))
    ax.set_ylabel(names[j] + (" (deg)" if panel["scale"] == "deg" else ""))
    _motion_note(ax, results)
    return [ax]


def _motions(fig, spec, panel, analyses, results) -> list[Axes]:
    """A classification's motions (:func:`.motions.plot_motions`), of state ``y`` (default the first)."""
    top, bottom = _two_rows(fig, spec)
    first = next((r for r in results[0] if "max_abs" in r), None)
    state = panel["y"] or (next(iter(first["max_abs"])) if first else "")
    plot_motions(results[0], analyses[0].options["param"], state, (top, bottom), panel["scale"])
    return [top, bottom]


DRAW: dict[str, Draw] = {
    "profile": _profile,
    "bifurcation": _bifurcation,
    "frequency-damping": _frequency_damping,
    "root-locus": _single(plot_root_locus),
    "damping": _single(plot_damping),
    "map": _single(plot_stability_map),
    "mode-shape": _mode_shape,
    "time-history": _time_history,
    "phase-plane": _phase_plane,
    "poincare": _poincare,
    "orbits": _orbits,
    "motions": _motions,
}


def draw_figure(
    panels: Sequence[Mapping[str, Any]],
    analyses: Mapping[str, Any],
    results: Mapping[str, Any],
    path: str | Path,
    title: str = "",
    size: tuple[float, float] | None = None,
    columns: int | None = None,
    dpi: int = 150,
) -> Path:
    """Draw every panel on a grid and save the PNG at ``path``.

    ``panels`` are checked panel tables (see :mod:`flutter_casadi.studies.problem_file`); ``analyses`` and
    ``results`` map analysis ids to the analysis and its result (a Sweep, Modes, StabilityMap or a
    list of Branch; None for a profile). Returns the path written.
    """
    import matplotlib.pyplot as plt

    n = len(panels)
    cols = columns or min(n, 3)
    rows = math.ceil(n / cols)
    tall = any(p["plot"] == "frequency-damping" for p in panels)
    fig = plt.figure(figsize=size or (5.2 * cols, (5.6 if tall else 4.3) * rows), layout="constrained")
    grid = fig.add_gridspec(rows, cols)
    for k, panel in enumerate(panels):
        ids = panel["analysis"]
        axes = DRAW[panel["plot"]](
            fig, grid[k // cols, k % cols], panel, [analyses[i] for i in ids], [results[i] for i in ids]
        )
        if panel["title"]:
            axes[0].set_title(panel["title"], fontsize="medium")
        if "x" in panel["log"]:
            axes[-1].set_xscale("log")
        if "y" in panel["log"]:
            axes[0].set_yscale("log")
        if panel["xlim"]:
            axes[-1].set_xlim(*panel["xlim"])
        if panel["ylim"]:
            axes[0].set_ylim(*panel["ylim"])
    if title:
        fig.suptitle(title)
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
