"""The smooth freeplay's convergence to the true deadband as ``e/d -> 0`` (figure 9 and figure 12
quantities).

For each ratio ``e/d`` the smooth (arctangent) model gives, from its problem files run with that
ratio (collocation on meshes adapted to the study's mesh tolerance for that figure and ratio,
``MESH_TOL``):

- figure 9 (K_psi = 0.3): the fold of cycles of the flutter branch, and the LCO at
  ``K_theta = 0.15`` (period, pitch extremes: event-located simulation of the smooth field, Newton on
  its Poincare map at ``theta = d``);
- figure 12 (K_psi = 0.2): the folds of the bowtie LCO family (the family through the orbit a
  simulation settles on at K_theta = 0.55), in their order along it, and the homoclinic value: the
  K_theta of the orbit of period ``HOMOCLINIC_PERIOD`` (a UZ point) on the families born at the Hopf
  points, which end at the homoclinic orbit (their period blow-up), the mean of the mirrored two.

The true deadband gives the same quantities from its segmented-orbit families
(:mod:`flutter_casadi.periodic.segmented_families`; the bowtie's four segments cross both corners:
inside, below, inside, above) and its simulation. Its bowtie family itself runs into the homoclinic
orbit (its K_theta converges while the period grows, through a cascade of PD and NS points, until the
fixed mesh no longer resolves it): its last orbit, the longest computed, gives the homoclinic value.
The differences and their observed rates ``log(diff_i / diff_j) / log(r_i / r_j)`` are the result,
with each smooth fold's ``error``: the change its location on a mesh of twice the intervals made
(None where it was not located there).
With ``reuse``, a smooth run already on disk (the same problem file, run to its end) is read, not
run again.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.branch import Branch
from ..core.continuation import Settings, locate_on_branch
from ..model.library.basic import basic_deadband, basic_freeplay
from ..model.piecewise import PiecewiseModel, deadband_model
from ..periodic.segmented import SegmentedOrbitProblem
from ..periodic.segmented_families import continue_segmented, problem_from_orbit
from ..simulation.piecewise import EventDrivenSimulator, periodic_orbit
from . import io
from .problem_file import load_problem_file
from .run import run_problem

RATIOS = (1e-2, 1e-3, 1e-4, 1e-5)
FIXED_K_THETA = 0.15
HOMOCLINIC_PERIOD = 2.5  # s: the bowtie orbit of this period stands for the homoclinic one
FIGURES = ("fig09", "fig12")
# the smooth runs' mesh error by figure (FIGURE@RATIO: at one e/d): figure 9's fold at e/d = 1e-5
# (corners 1e-5 d wide) needs 1e-8; figure 12's folds at 1e-4 move by <= 1.4e-9 from 1e-7 to 1e-8
# (results/fig12/refinement.md), where 1e-8 ran past 20 minutes and 6 GB; at 1e-5 they are off by up
# to 8e-8 at 1e-7, and at 1e-8 the fourth is not located on the refined mesh (4.8e-7 off)
MESH_TOL = {"fig09": 1e-8, "fig12": 1e-7, "fig12@1e-05": 5e-9}
FOLDS = 5  # the bowtie family's folds of cycles, from its start at K_theta = 0.55 to the homoclinic
PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
FIG09 = {"K_psi": 0.3, "K_theta": FIXED_K_THETA}
FIG12 = {"K_psi": 0.2, "K_theta": 0.55}
BOWTIE_START = [0.0061, 0.0, 0.0, 0.0]  # settles on the bowtie LCO at FIG12 (problems/fig12.toml)
SETTINGS = Settings(ds=0.005, ds_max=0.02, max_steps=400)
KEYS = ("LPC", "period", "theta_max", "theta_min", *(f"bowtie_LPC{k + 1}" for k in range(FOLDS)), "HOM")


def _lco(pmodel: PiecewiseModel, params: Mapping[str, float]) -> dict[str, float]:
    """Period and theta extremes of the stable LCO at ``params`` (simulated, Newton on the section)."""
    sim = EventDrivenSimulator(pmodel, params)
    orbit = periodic_orbit(
        pmodel, params, [0.002, 0.0004, 0, 0], 20.0, "upper", -1, extremes=["theta"], simulator=sim
    )
    lo, hi = orbit.extremes["theta"]
    return {"period": orbit.period, "theta_min": lo, "theta_max": hi}


def _segmented_family(pmodel: PiecewiseModel, params: Mapping[str, float], start, transient: float):
    """The segmented family through the orbit the run from ``start`` settles on after ``transient``."""
    sim = EventDrivenSimulator(pmodel, params)
    orbit = periodic_orbit(pmodel, params, start, transient=transient, simulator=sim)
    problem = problem_from_orbit(sim, orbit, "K_theta")
    return problem, continue_segmented(problem, settings=SETTINGS)


def deadband_values() -> dict[str, Any]:
    """The true deadband's figure 9 fold of cycles, grazing points and LCO at ``FIXED_K_THETA``."""
    model = basic_deadband()
    _, branch = _segmented_family(model, FIG09, [0.002, 0.0004, 0, 0], 20.0)
    folds = [s.params["K_theta"] for s in branch.special_of("LPC")]
    grazings = sorted(s.params["K_theta"] for s in branch.special_of("GR"))
    return {"LPC": max(folds), "GR": grazings, **_lco(model, FIG09)}


def period_crossing(problem: SegmentedOrbitProblem, branch: Branch, period: float) -> float:
    """``K_theta`` where the family's period last passes ``period`` (towards its end), located on it."""
    periods = branch.column("period") - period
    crossings = np.flatnonzero(periods[:-1] * periods[1:] <= 0)
    if not crossings.size:
        return float("nan")
    i = int(crossings[-1])
    found = locate_on_branch(
        problem,
        lambda u: float(problem.durations(u).sum() - period),
        branch.points[i].u,
        branch.points[i + 1].u,
    )
    u = branch.points[i].u if found is None else found[0]
    return float(u[problem.parameter_index])


def deadband_bowtie() -> dict[str, Any]:
    """The true deadband's bowtie family (figure 12): its folds in order, its last (longest) orbit's
    K_theta (the homoclinic value) and period, its orbit of period ``HOMOCLINIC_PERIOD``, its
    signature and why its ends ended."""
    problem, branch = _segmented_family(basic_deadband(), FIG12, BOWTIE_START, 15.0)
    folds = [s.params["K_theta"] for s in branch.special_of("LPC")]
    last = branch.points[-1]
    return {
        **{f"bowtie_LPC{k + 1}": value for k, value in enumerate(folds[:FOLDS])},
        "HOM": last.values["K_theta"],
        "HOM_period": last.values["period"],
        "bowtie_at_homoclinic_period": period_crossing(problem, branch, HOMOCLINIC_PERIOD),
        "bowtie_signature": list(problem.signature.regions),
        "bowtie_stops": [stop.message for stop in branch.stops],
    }


def mesh_tolerances(specs: Sequence[str] = ()) -> dict[str, float]:
    """``MESH_TOL`` with ``specs`` applied in order: ``TOL`` sets every figure's at every ratio,
    ``FIGURE=TOL`` one figure's at every ratio, ``FIGURE@RATIO=TOL`` one figure's at one ratio."""
    tols = dict(MESH_TOL)
    for spec in specs:
        key, _, value = spec.rpartition("=")
        name, at, ratio = key.partition("@")
        if key and name not in FIGURES:
            raise ValueError(f"{spec!r}: no figure {name!r} in the study ({', '.join(FIGURES)})")
        if at:
            tols[f"{name}@{float(ratio):g}"] = float(value)
            continue
        tols = {k: v for k, v in tols.items() if key and k.partition("@")[0] != key}
        tols.update({k: float(value) for k in ([key] if key else FIGURES)})
    return tols


def mesh_tol_of(tols: Mapping[str, float], name: str, ratio: float) -> float:
    """The mesh tolerance of figure ``name`` at ``e/d = ratio`` in ``tols`` (:func:`mesh_tolerances`)."""
    return tols.get(f"{name}@{ratio:g}", tols[name])


def _problem_text(name: str, ratio: float, mesh_tol: float, *lines: str) -> str:
    text = re.sub(r"(?m)^eps_ratio = .*$", f"eps_ratio = {ratio!r}", (PROBLEMS / f"{name}.toml").read_text())
    keys = "\n".join([f"mesh_tol = {mesh_tol!r}", *lines])
    return re.sub(r"(?m)^periodic = true$", f"periodic = true\n{keys}", text, count=1)


def smooth_problem(name: str, ratio: float, out_dir: Path, mesh_tol: float, *lines: str) -> Path:
    """``problems/NAME.toml`` at ``e/d = ratio``, its cycles' meshes adapted to ``mesh_tol`` (and the
    TOML ``lines`` added to its periodic analysis), written as ``NAME-ed<ratio>.toml`` into ``out_dir``."""
    path = out_dir / f"{name}-ed{ratio:g}.toml"
    path.write_text(_problem_text(name, ratio, mesh_tol, *lines))
    return path


def finished_run(path: Path) -> dict[str, Any] | None:
    """The summary of the run of problem file ``path`` in the directory of its stem, if it ran to its
    end (every analysis recorded, not interrupted); else None."""
    summary_path = path.parent / path.stem / "summary.json"
    if not summary_path.is_file():
        return None
    summary = json.loads(summary_path.read_text())
    analyses = load_problem_file(path).analyses
    done = {record["id"] for record in summary.get("analyses", [])} >= {a.id for a in analyses}
    return summary if done and not summary.get("interrupted") else None


def smooth_run(
    name: str, ratio: float, out_dir: Path, mesh_tol: float, *lines: str, reuse: bool = False
) -> dict[str, Any]:
    """:func:`smooth_problem` run into ``out_dir/NAME-ed<ratio>``; its summary. With ``reuse``, a
    finished run of the same problem file there is read instead."""
    path = out_dir / f"{name}-ed{ratio:g}.toml"
    if reuse and path.is_file() and path.read_text() == _problem_text(name, ratio, mesh_tol, *lines):
        summary = finished_run(path)
        if summary is not None:
            return summary
    path = smooth_problem(name, ratio, out_dir, mesh_tol, *lines)
    run_problem(path, out_dir / path.stem)
    return json.loads((out_dir / path.stem / "summary.json").read_text())


def smooth_values(
    ratio: float, out_dir: Path, mesh_tol: Mapping[str, float] = MESH_TOL, reuse: bool = False
) -> dict[str, Any]:
    """The smooth model's figure 9 fold of cycles and LCO at ``FIXED_K_THETA``, and its figure 12
    bowtie folds and homoclinic value, at ``e/d = ratio`` (``mesh_tol``: :func:`mesh_tol_of`)."""
    summary = smooth_run("fig09", ratio, out_dir, mesh_tol_of(mesh_tol, "fig09", ratio), reuse=reuse)
    cycles = [b for b in summary["branches"] if b["kind"] == "periodic"]
    folds = [s for b in cycles for s in b["special_points"] if s["type"] == "LPC"]
    fold = max(folds, key=lambda s: s["params"]["K_theta"], default=None)
    smooth = basic_freeplay()
    sectioned = deadband_model("smooth-sectioned", lambda side: smooth, "theta", "delta")
    lco = _lco(sectioned, {**FIG09, "eps_ratio": ratio})
    marks = f"period_marks = [{HOMOCLINIC_PERIOD!r}]"
    summary = smooth_run("fig12", ratio, out_dir, mesh_tol_of(mesh_tol, "fig12", ratio), marks, reuse=reuse)
    cycles = [b for b in summary["branches"] if b["kind"] == "periodic"]
    (bowtie,) = [b for b in cycles if b["parent"] is None]
    bowtie_folds = [s for s in bowtie["special_points"] if s["type"] == "LPC"][:FOLDS]
    hopf = [s for b in cycles if b["parent"] is not None for s in b["special_points"]]
    marked = [
        s["params"]["K_theta"]
        for s in hopf
        if s["type"] == "UZ" and abs(s["period"] - HOMOCLINIC_PERIOD) < 1e-9
    ]
    return {
        "eps_ratio": ratio,
        "LPC": fold["params"]["K_theta"] if fold else float("nan"),
        "LPC_error": fold.get("error") if fold else None,
        **lco,
        **{f"bowtie_LPC{k + 1}": s["params"]["K_theta"] for k, s in enumerate(bowtie_folds)},
        "bowtie_LPC_errors": [s.get("error") for s in bowtie_folds],
        "HOM": float(np.mean(marked)) if marked else float("nan"),
        "HOM_blow_up": [s["params"]["K_theta"] for s in hopf if s["type"] == "HOM"],
    }


def observed_rates(ratios: Sequence[float], differences: Sequence[float]) -> list[float]:
    """``log(d_i / d_(i+1)) / log(r_i / r_(i+1))`` between consecutive ratios."""
    r, d = np.asarray(ratios, float), np.abs(np.asarray(differences, float))
    return (np.log(d[:-1] / d[1:]) / np.log(r[:-1] / r[1:])).tolist()


def convergence_study(
    out_dir: str | Path,
    ratios: Sequence[float] = RATIOS,
    mesh_tol: Mapping[str, float] = MESH_TOL,
    reuse: bool = False,
) -> dict[str, Any]:
    """Smooth against true deadband for each ratio, the smooth runs' cycles on meshes adapted to
    ``mesh_tol`` (by figure and ratio, :func:`mesh_tolerances`; ``reuse``: finished runs are read);
    writes ``convergence.json`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sharp = {**deadband_values(), **deadband_bowtie()}
    rows = [smooth_values(r, out, mesh_tol, reuse) for r in ratios]
    differences = {k: [row.get(k, np.nan) - sharp.get(k, np.nan) for row in rows] for k in KEYS}
    result = {
        "ratios": list(ratios),
        "fixed_K_theta": FIXED_K_THETA,
        "homoclinic_period": HOMOCLINIC_PERIOD,
        "mesh_tol": dict(mesh_tol),
        "deadband": sharp,
        "smooth": rows,
        "differences": differences,
        "rates": {k: observed_rates(ratios, differences[k]) for k in KEYS},
    }
    io.write_json(out / "convergence.json", result)  # NaN (a value not found) as null
    return result
