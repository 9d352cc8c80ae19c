"""The unsafe region drawn: its outline shaded, the outer (nonlinear) boundary as one curve and
the linear boundary of the same diagrams beside it (paper figs 14, 19)."""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from . import style

UNSAFE_COLOR = "#f4a582"
OUTER_LINE = {"color": "darkred", "linewidth": 2.0}
LINEAR_MARKS = {"color": "black", "marker": "+", "linestyle": "none", "markersize": 6}


def plot_unsafe_region(
    region, ax: plt.Axes | None = None, x_scale: float = 1.0, color: str = UNSAFE_COLOR, label: str = ""
) -> plt.Figure:
    """The region's outline (``region.outline``: its slices joined along the curves that bound them,
    or straight) shaded, its outer boundary as one curve, the
    linear boundary (the diagrams' own Hopf values, +) and the diagrams' folds of cycles.
    ``region``: an :class:`~flutter_casadi.studies.unsafe.UnsafeRegion`, its first parameter on x
    (times ``x_scale``)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(6.0, 5.4))
    drawn = region.outline
    slices = sorted(region.slices, key=lambda s: s.value)
    y = np.array([s.value for s in slices])
    label, outer_label = label or "unsafe: stable LCO beside a stable equilibrium", label or "outer boundary"
    compare = color != UNSAFE_COLOR  # one of several regions: lighter, no markers
    fill = {"color": color, "alpha": 0.3 if compare else 1.0, "linewidth": 0, "zorder": 0.5}
    for polygon in drawn.polygons:
        ax.fill(polygon[:, 0] * x_scale, polygon[:, 1], **fill, label=label)
        label = None
    outer = drawn.outer
    if compare:
        ax.plot(outer[:, 0] * x_scale, outer[:, 1], color=color, linewidth=2.0, zorder=3, label=None)
        ax.set_xlabel(region.param)
        ax.set_ylabel(region.second)
        return ax.figure
    ax.plot(outer[:, 0] * x_scale, outer[:, 1], **OUTER_LINE, zorder=3, label=outer_label)
    linear = np.array([s.linear for s in slices])
    ax.plot(linear * x_scale, y, **LINEAR_MARKS, zorder=3, label="linear boundary (diagrams)")
    folds = [(x, s.value) for s in slices for x in s.folds]
    if folds:
        fx, fy = np.array(folds).T
        marker = {**style.MARKERS["LPC"], "markersize": 2.5}
        ax.plot(fx * x_scale, fy, linestyle="none", zorder=3, alpha=0.6, label="LPC (diagrams)", **marker)
    ax.set_xlabel(region.param)
    ax.set_ylabel(region.second)
    ax.legend(fontsize="x-small", loc="best")
    return ax.figure


def plot_unsafe_regions(regions, labels, path) -> str:
    """Several unsafe regions (a study's, one per job) on one panel, each in its own colour with its
    outer boundary, labelled; saved as PNG at ``path`` (returned)."""
    fig, ax = plt.subplots(figsize=(7.0, 5.4), layout="constrained")
    colors = plt.get_cmap("viridis")(np.linspace(0.0, 0.85, max(len(regions), 1)))
    for region, label, color in zip(regions, labels, colors, strict=False):
        plot_unsafe_region(region, ax=ax, color=matplotlib.colors.to_hex(color), label=label)
    ax.legend(fontsize="x-small", loc="best")
    ax.set_title("unsafe regions (shaded) and their outer boundaries", fontsize="medium")
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return str(path)
