"""The figure of the smooth freeplay's convergence to the true deadband, and the command that makes it:

    python -m flutter_casadi.plot.deadband_convergence [-o results/deadband-convergence]

Left: the figure 9 fold of cycles and the LCO's period and pitch extremes at K_theta = 0.15, smooth
minus true deadband, against e/d (log-log, with the observed rates); right: the values themselves.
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

from ..studies.deadband_convergence import convergence_study  # noqa: E402

LABELS = {
    "LPC": "fold of cycles K_theta",
    "period": "period at K_theta = 0.15",
    "theta_max": "max theta at K_theta = 0.15",
    "theta_min": "min theta at K_theta = 0.15",
}


def convergence_figure(result: Mapping[str, Any], path: str | Path) -> Path:
    """Draw ``result`` (of :func:`~flutter_casadi.studies.deadband_convergence.convergence_study`)."""
    ratios = np.asarray(result["ratios"])
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    for key, label in LABELS.items():
        sharp = result["deadband"][key]
        rel = np.abs(np.asarray(result["differences"][key])) / abs(sharp)
        rates = ", ".join(f"{r:.2f}" for r in result["rates"][key])
        left.loglog(ratios, rel, "o-", label=f"{label} (rates {rates})")
    left.set_xlabel("e/d")
    left.set_ylabel("|smooth - true deadband| / |true deadband|")
    left.set_title("convergence to the true deadband")
    left.legend(fontsize=7)
    left.grid(True, which="both", alpha=0.3)
    lpc = [row["LPC"] for row in result["smooth"]]
    right.semilogx(ratios, lpc, "o-", label="smooth (fig09 at e/d)")
    right.axhline(result["deadband"]["LPC"], color="k", ls="--", label="true deadband")
    right.set_xlabel("e/d")
    right.set_ylabel("fold of cycles K_theta")
    right.set_title("figure 9 fold of cycles")
    right.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--out", default="results/deadband-convergence")
    args = parser.parse_args(argv)
    result = convergence_study(args.out)
    convergence_figure(result, Path(args.out) / "deadband-convergence.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
