"""Running one problem file: every analysis, its data on disk, its figure and summary.

:func:`run_problem` runs the analyses of a :class:`~.problem_file.ProblemFile` in order and
writes, into the results directory (default ``results/NAME/``): ``summary.json`` (the layout of
:mod:`flutter_casadi.studies.io`, each branch tagged with its ``analysis``, plus an ``analyses`` list with
one record per analysis), one NPZ per branch (``branch_<id>.npz``) and per other analysis
(``<kind>_<id>.npz``; a classification's records as ``classification_<id>.json``, and with
``monodromy`` the integrated Floquet multipliers of the periodic special points as
``monodromy.json``), the figure ``NAME.png`` and ``summary.md`` (the special points found).
Results are written after every analysis, so an interrupted or failed study keeps what it did; a
signal (SIGINT, SIGTERM) stops the run with what exists written, figure and summary.md included.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from typing import Any

import numpy as np

from .. import linear
from ..core import interrupt
from ..model.ode import Model
from ..model.stiffness import atan_freeplay, atan_freeplay_slope_at_zero
from . import io
from .analyses import branches_of, run_analysis
from .problem_file import Analysis, ProblemFile, load_problem_file
from .report import write_markdown
from .schema import BRANCH_KINDS

MONODROMY = "monodromy.json"  # {analysis id: records of simulation.monodromy.monodromy_records}


@dataclass
class ProblemResult:
    """What a study produced: the problem, the results directory, the figure, per-analysis results
    (those that ran) and whether a signal or an interrupted branch stopped it."""

    problem: ProblemFile
    out_dir: Path
    figure: Path | None
    results: dict[str, Any]
    interrupted: bool = False


def save_analysis(out_dir: Path, model: Model, analysis: Analysis, result: Any) -> dict[str, Any]:
    """Write one analysis's arrays (branches through :func:`io.write_branch`); return its record."""
    record: dict[str, Any] = {"id": analysis.id, "kind": analysis.kind, "params": analysis.params}
    name = f"{analysis.kind}.npz" if analysis.id == analysis.kind else f"{analysis.kind}_{analysis.id}.npz"
    if analysis.kind in BRANCH_KINDS:
        for b in result:
            io.write_branch(out_dir, b, model, extra={"analysis": analysis.id})
        param = analysis.options.get("param") or analysis.options["second"]
        return {**record, "param": param, "branches": [b.id for b in result]}
    if analysis.kind == "profile" and analysis.options["quantity"] == "slope-at-zero":
        o = analysis.options
        ratio = np.geomspace(*o["ratio_range"], 201)
        io.write_arrays(
            out_dir, name, {"eps_ratio": ratio, "slope": atan_freeplay_slope_at_zero(o["K"], ratio)}
        )
        return {**record, "arrays": name}
    if analysis.kind == "profile":
        o = analysis.options
        lo, hi = o["range"] or (-3 * o["d"], 3 * o["d"])
        alpha = np.linspace(lo, hi, 801)
        curves = {f"M_e{k}": atan_freeplay(alpha, o["K"], o["d"], e) for k, e in enumerate(o["e"])}
        io.write_arrays(out_dir, name, {"alpha": alpha, "e": np.array(o["e"]), **curves})
        return {**record, "arrays": name}
    if analysis.kind == "simulate":
        columns = {name: result.y[:, i] for i, name in enumerate(model.states)}
        crossings = {f"cross_{name}": result.y_cross[:, i] for i, name in enumerate(model.states)}
        final = dict(zip(model.states, map(float, result.y[-1]), strict=True))
        record |= {"arrays": name, "final_state": final, "n_crossings": int(result.t_cross.size)}
        estimate = result.derived.get("lyapunov")
        if estimate is not None:
            columns |= {"lyapunov_times": estimate.times, "lyapunov_running": estimate.running}
            record["lyapunov"] = {"exponent": estimate.exponent, "halves": list(map(float, estimate.halves)),
                                  "resolution": float(estimate.resolution)}  # fmt: skip
        if "motion" in result.derived:
            record["motion"] = io.jsonable(result.derived["motion"].as_dict())
        io.write_arrays(out_dir, name, {"t": result.t, **columns, "t_cross": result.t_cross, **crossings})
        return record
    if analysis.kind == "classification":
        name = name.replace(".npz", ".json")
        io.write_json(out_dir / name, {"param": analysis.options["param"], "records": result})
        param, keys = analysis.options["param"], ("kind", "exponent")
        motions = [{param: r[param], **{k: r.get(k) for k in keys}} for r in result]
        return {**record, "param": param, "simulation": analysis.options["simulation"], "file": name,
                "motions": motions}  # fmt: skip
    if analysis.kind == "unsafe":
        io.write_arrays(out_dir, name, result.arrays())
        for b in result.curves:  # the curves it traced
            io.write_branch(out_dir, b, model, extra={"analysis": analysis.id})
        traced = {"branches": [b.id for b in result.curves]}
        return {**record, "arrays": name, **io.jsonable(result.record()), **traced}
    if analysis.kind == "modes":
        arrays = {"eigenvalues": result.eigenvalues, "vectors": result.vectors}
        io.write_arrays(out_dir, name, {**arrays, "frequency": result.frequency, "damping": result.damping})
        return {**record, "arrays": name, "eigenvalues": io.complex_pairs(result.eigenvalues)}
    if analysis.kind == "sweep":
        io.write_arrays(out_dir, name, sweep_arrays(result))
        crossings = [{**vars(c), "eigenvalue": io.jsonable(c.eigenvalue)} for c in result.crossings()]
        return {
            **record,
            "param": result.param,
            "arrays": name,
            "modes": result.mode_names,
            "crossings": crossings,
        }
    io.write_arrays(out_dir, name, map_arrays(result))
    curves = [{"type": b.type, "n_points": len(b.x)} for b in result.boundaries]
    return {**record, "x": result.x_param, "y": result.y_param, "arrays": name, "boundaries": curves}


def sweep_arrays(s: linear.Sweep) -> dict[str, np.ndarray]:
    """A sweep's arrays: ``values`` (and the same under the parameter's name), tracked spectra."""
    return {
        "values": s.values,
        s.param: s.values,
        "eigenvalues": s.eigenvalues,
        "frequency": s.frequency,
        "damping": s.damping,
        "mode_names": np.array(s.mode_names),
    }


def map_arrays(m: linear.StabilityMap) -> dict[str, np.ndarray]:
    """A map's grid (``x_values``, ``y_values``, ``codes``); boundary k as ``boundary<k>_x/_y/_omega``."""
    arrays = {"x_values": m.x_values, "y_values": m.y_values, "codes": m.codes}
    for k, b in enumerate(m.boundaries):
        arrays |= {f"boundary{k}_x": b.x, f"boundary{k}_y": b.y, f"boundary{k}_omega": b.omega}
    return arrays


def run_problem(
    path: str | Path | ProblemFile, out_dir: str | Path | None = None, progress: bool = False
) -> ProblemResult:
    """Run every analysis of the problem file at ``path`` (or of one already read); write data, figure
    and summary.md.

    Raises :class:`InputError` for a bad file before anything runs; any later
    :class:`~flutter_casadi.errors.FlutterError` leaves the results of the finished analyses on
    disk. A stop (a handled signal, :mod:`flutter_casadi.core.interrupt`, or an interrupted branch)
    ends the run after what exists is written: summary.json marked ``"interrupted": true``, the
    figure of the panels whose analyses ran, summary.md; the result says ``interrupted``.
    ``progress`` shows a bar of the analyses, with the running one's id (each branch has its own).
    """
    problem = path if isinstance(path, ProblemFile) else load_problem_file(path)
    import_module("flutter_casadi.plot.figure")  # a second to load: first, so that a stop draws at once

    out = Path(out_dir) if out_dir is not None else Path("results") / problem.name
    extra = {"title": problem.title, "problem": str(problem.path), "analyses": []}
    io.start_results(out, problem.model, problem.params, extra)
    results: dict[str, Any] = {}
    records: dict[str, dict[str, Any]] = {}
    monodromies: dict[str, list[dict[str, Any]]] = {}  # by analysis id
    next_id, stopped = 0, False
    bar = _bar(problem, progress)
    try:
        with interrupt.partial():  # a signal ends the loop; what exists is written below
            for analysis in problem.analyses:
                if bar:
                    bar.set_postfix_str(f"{analysis.id} ({analysis.kind})", refresh=True)
                result = run_analysis(problem, analysis, progress, next_id, results)
                results[analysis.id] = result
                records[analysis.id] = save_analysis(out, problem.model, analysis, result)
                if analysis.options.get("monodromy"):
                    from ..simulation.monodromy import monodromy_records

                    monodromies[analysis.id] = monodromy_records(problem.model, result)
                    io.write_json(out / MONODROMY, monodromies)
                    records[analysis.id]["monodromy"] = MONODROMY
                io.update_summary(out, analyses=list(records.values()))
                branches = branches_of(analysis.kind, result)
                next_id += len(branches)
                stopped = interrupt.stopping(branches) or (analysis.kind == "unsafe" and result.interrupted)
                if stopped:
                    break
                if bar:
                    bar.update()
    finally:
        if bar:
            bar.close()

    def finish(stopped: bool) -> Path | None:
        for analysis in problem.analyses:  # one that a signal caught before it was saved
            if analysis.id in results and analysis.id not in records:
                records[analysis.id] = save_analysis(out, problem.model, analysis, results[analysis.id])
        panels = [p for p in problem.panels if all(i in results for i in p["analysis"])]
        figure = draw_problem_figure(problem, panels, results, out) if panels else None
        plots = [figure.name] if figure else []
        mark = {"interrupted": True} if stopped else {}
        io.update_summary(out, analyses=list(records.values()), plots=plots, **mark)
        write_markdown(out, problem, results, list(records.values()))
        return figure

    stopped = stopped or interrupt.stopping()
    figure = interrupt.keep(finish, stopped)
    return ProblemResult(problem, out, figure, results, stopped or interrupt.stopping())


def _bar(problem: ProblemFile, show: bool):
    """A bar of the problem's analyses (on a terminal: the command line decides)."""
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=len(problem.analyses), desc=problem.name, unit="analysis", dynamic_ncols=True)


def draw_problem_figure(
    problem: ProblemFile, panels: list[dict[str, Any]], results: Mapping[str, Any], out: Path
) -> Path:
    """The problem's figure of ``panels`` from ``results`` (by analysis id) as ``out/NAME.png``."""
    from ..plot.figure import draw_figure

    f = problem.figure
    return draw_figure(
        panels,
        {a.id: a for a in problem.analyses},
        results,
        out / f"{problem.name}.png",
        title=f["title"] or problem.title,
        size=f["size"],
        columns=f["columns"],
        dpi=f["dpi"],
    )


# ---- special points as a table --------------------------------------------------------------------
