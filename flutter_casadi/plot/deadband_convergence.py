"""The figure of the smooth freeplay's convergence to the true deadband, and the command that makes it:

    python -m flutter_casadi.plot.deadband_convergence [-o results/deadband-convergence]
        [--mesh-tol [FIGURE[@RATIO]=]TOL ...] [--reuse]

Top: figure 9 (K_psi = 0.3), the fold of cycles and the LCO's period and pitch extremes at
K_theta = 0.15; bottom: figure 12 (K_psi = 0.2), the bowtie family's folds and its homoclinic value.
Left: smooth minus true deadband, relative, against e/d (log-log, with the observed rates); right:
the values themselves against the true deadband's.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..studies.deadband_convergence import FOLDS, MESH_TOL, convergence_study, mesh_tolerances  # noqa: E402

FIG09_LABELS = {
    "LPC": "fold of cycles K_theta",
    "period": "period at K_theta = 0.15",
    "theta_max": "max theta at K_theta = 0.15",
    "theta_min": "min theta at K_theta = 0.15",
}
FIG12_LABELS = {
    **{f"bowtie_LPC{k + 1}": f"bowtie fold {k + 1} K_theta" for k in range(FOLDS)},
    "HOM": "homoclinic K_theta",
}


def _differences(ax, result: Mapping[str, Any], labels: Mapping[str, str], title: str) -> None:
    ratios = np.asarray(result["ratios"])
    for key, label in labels.items():
        sharp = result["deadband"].get(key)
        if sharp is None:
            continue
        rel = np.abs(np.asarray(result["differences"][key], dtype=float)) / abs(sharp)
        rates = ", ".join("-" if r is None else f"{r:.2f}" for r in result["rates"][key])
        label = label.format(T=result.get("homoclinic_period", 0.0))
        ax.loglog(ratios, rel, "o-", label=f"{label} (rates {rates})")
    ax.set_xlabel("e/d")
    ax.set_ylabel("|smooth - true deadband| / |true deadband|")
    ax.set_title(title)
    ax.legend(fontsize=6)
    ax.grid(True, which="both", alpha=0.3)


def _values(ax, result: Mapping[str, Any], keys: tuple[str, ...], labels: Mapping[str, str], title: str):
    ratios = np.asarray(result["ratios"])
    for key in keys:
        label = labels[key].format(T=result.get("homoclinic_period", 0.0))
        values = np.array([np.nan if row.get(key) is None else row[key] for row in result["smooth"]])
        (line,) = ax.semilogx(ratios, values, "o-", label=f"smooth: {label}")
        if result["deadband"].get(key) is not None:
            ax.axhline(result["deadband"][key], color=line.get_color(), ls="--", lw=0.8)
    ax.set_xlabel("e/d")
    ax.set_ylabel("K_theta (dashed: true deadband)")
    ax.set_title(title)
    ax.legend(fontsize=7)


def convergence_figure(result: Mapping[str, Any], path: str | Path) -> Path:
    """Draw ``result`` (of :func:`~flutter_casadi.studies.deadband_convergence.convergence_study`)."""
    fig, ((top_left, top_right), (bottom_left, bottom_right)) = plt.subplots(2, 2, figsize=(12, 8.4))
    _differences(top_left, result, FIG09_LABELS, "figure 9 (K_psi = 0.3): convergence to the true deadband")
    _values(top_right, result, ("LPC",), FIG09_LABELS, "figure 9 fold of cycles")
    _differences(bottom_left, result, FIG12_LABELS, "figure 12 (K_psi = 0.2): the bowtie LCO")
    _values(
        bottom_right, result, ("bowtie_LPC1", "HOM"), FIG12_LABELS, "figure 12 outermost fold, homoclinic"
    )
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--out", default="results/deadband-convergence")
    defaults = ", ".join(f"{k}={v:g}" for k, v in MESH_TOL.items())
    parser.add_argument(
        "--mesh-tol",
        action="append",
        default=[],
        metavar="[FIGURE[@RATIO]=]TOL",
        help=f"the smooth runs' mesh error: every figure's, one's, or one's at one e/d (default {defaults})",
    )
    parser.add_argument(
        "--reuse", action="store_true", help="read the smooth runs already finished in the output directory"
    )
    args = parser.parse_args(argv)
    try:
        mesh_tol = mesh_tolerances(args.mesh_tol)
    except ValueError as exc:
        parser.error(str(exc))
    result = convergence_study(args.out, mesh_tol=mesh_tol, reuse=args.reuse)
    convergence_figure(result, Path(args.out) / "deadband-convergence.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
