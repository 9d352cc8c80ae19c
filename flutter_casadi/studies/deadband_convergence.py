"""The smooth freeplay's convergence to the true deadband as ``e/d -> 0`` (figure 9 quantities).

For each ratio ``e/d``, the smooth (arctangent) model gives the fold of cycles of the figure 9
flutter branch (``problems/fig09.toml`` run with that ratio: collocation with adapted meshes) and
the LCO at ``K_theta = 0.15`` (period, pitch extremes: event-located simulation of the smooth field,
Newton on its Poincare map at ``theta = d``). The true deadband gives the same quantities from the
segmented-orbit family (:mod:`flutter_casadi.periodic.segmented_families`) and its simulation. The
differences and their observed rates ``log(diff_i / diff_j) / log(r_i / r_j)`` are the result.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.continuation import Settings
from ..model.library.basic import basic_deadband, basic_freeplay
from ..model.piecewise import deadband_model
from ..periodic.segmented_families import continue_segmented, problem_from_orbit
from ..simulation.piecewise import EventDrivenSimulator, periodic_orbit
from .run import run_problem

RATIOS = (1e-2, 1e-3, 1e-4, 1e-5)
FIXED_K_THETA = 0.15
FIG09 = Path(__file__).resolve().parents[2] / "problems" / "fig09.toml"


def _lco(pmodel, params: dict[str, float]) -> dict[str, float]:
    """Period and theta extremes of the stable LCO at ``params`` (simulated, Newton on the section)."""
    sim = EventDrivenSimulator(pmodel, params)
    orbit = periodic_orbit(
        pmodel, params, [0.002, 0.0004, 0, 0], 20.0, "upper", -1, extremes=["theta"], simulator=sim
    )
    lo, hi = orbit.extremes["theta"]
    return {"period": orbit.period, "theta_min": lo, "theta_max": hi}


def deadband_values() -> dict[str, Any]:
    """The true deadband's fold of cycles, grazing points and LCO at ``FIXED_K_THETA``."""
    model = basic_deadband()
    params = {"K_psi": 0.3, "K_theta": FIXED_K_THETA}
    sim = EventDrivenSimulator(model, params)
    orbit = periodic_orbit(model, params, [0.002, 0.0004, 0, 0], transient=20.0, simulator=sim)
    branch = continue_segmented(
        problem_from_orbit(sim, orbit, "K_theta"), settings=Settings(ds=0.005, ds_max=0.02, max_steps=400)
    )
    special = {s.type: [] for s in branch.special}
    for s in branch.special:
        special[s.type].append(float(s.params["K_theta"]))
    return {"LPC": max(special["LPC"]), "GR": sorted(special["GR"]), **_lco(model, params)}


def smooth_values(ratio: float, out_dir: Path) -> dict[str, Any]:
    """The smooth model's fold of cycles (figure 9 at ``e/d = ratio``) and LCO at ``FIXED_K_THETA``."""
    text = re.sub(r"(?m)^eps_ratio = .*$", f"eps_ratio = {ratio!r}", FIG09.read_text())
    path = out_dir / f"fig09-ed{ratio:g}.toml"
    path.write_text(text)
    run_problem(path, out_dir / f"fig09-ed{ratio:g}")
    summary = json.loads((out_dir / f"fig09-ed{ratio:g}" / "summary.json").read_text())
    folds = [
        s["params"]["K_theta"]
        for b in summary["branches"]
        if b["kind"] == "periodic"
        for s in b["special_points"]
        if s["type"] == "LPC"
    ]
    smooth = basic_freeplay()
    sectioned = deadband_model("smooth-sectioned", lambda side: smooth, "theta", "delta")
    lco = _lco(sectioned, {"K_psi": 0.3, "K_theta": FIXED_K_THETA, "eps_ratio": ratio})
    return {"eps_ratio": ratio, "LPC": max(folds) if folds else float("nan"), **lco}


def observed_rates(ratios: Sequence[float], differences: Sequence[float]) -> list[float]:
    """``log(d_i / d_(i+1)) / log(r_i / r_(i+1))`` between consecutive ratios."""
    r, d = np.asarray(ratios, float), np.abs(np.asarray(differences, float))
    return (np.log(d[:-1] / d[1:]) / np.log(r[:-1] / r[1:])).tolist()


def convergence_study(out_dir: str | Path, ratios: Sequence[float] = RATIOS) -> dict[str, Any]:
    """Smooth against true deadband for each ratio; writes ``convergence.json`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sharp = deadband_values()
    rows = [smooth_values(r, out) for r in ratios]
    keys = ("LPC", "period", "theta_max", "theta_min")
    differences = {k: [row[k] - sharp[k] for row in rows] for k in keys}
    result = {
        "ratios": list(ratios),
        "fixed_K_theta": FIXED_K_THETA,
        "deadband": sharp,
        "smooth": rows,
        "differences": differences,
        "rates": {k: observed_rates(ratios, differences[k]) for k in keys},
    }
    (out / "convergence.json").write_text(json.dumps(result, indent=2))
    return result
