"""A problem's figure and summary drawn again from its results directory, nothing recomputed.

:func:`replot` reads what :func:`~.run.run_problem` wrote (``summary.json`` with one record per
analysis, the branches' and the analyses' arrays) and draws the panels of the problem file as it
is now, so that a panel's limits, titles or layout change without rerunning a study of hours; it
writes ``summary.md`` again from the same results. An unsafe region's outline is drawn again along
the curves its analysis names. Simulations and sweeps
keep only part of their result on disk (no integrator statistics, no untracked eigenvectors), and
orbit profiles are kept without their meshes: a panel that draws one of these is an
:class:`InputError`, as is a panel whose analysis has no saved result.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, parsed_file
from ..linear.modes import Modes
from ..linear.stability_map import Boundary, StabilityMap
from . import io
from .problem_file import Analysis, ProblemFile, load_problem_file
from .report import write_markdown
from .schema import BRANCH_KINDS
from .unsafe import UnsafeRegion

REDRAWN = (*BRANCH_KINDS, "unsafe", "map", "modes", "classification", "profile")
TABLED = (*BRANCH_KINDS, "unsafe")  # what summary.md tables from results (the others: from records)
PROFILES = ("orbits",)  # plots of orbit profiles, whose meshes are not kept on disk


def replot(path: str | Path | ProblemFile, out_dir: str | Path | None = None) -> Path:
    """Draw the figure of the problem file at ``path`` from its results in ``out_dir`` (default
    ``results/NAME/``) into ``out_dir/NAME.png`` and write ``out_dir/summary.md`` again; return the
    figure's path."""
    from .run import draw_problem_figure

    problem = path if isinstance(path, ProblemFile) else load_problem_file(path)
    out = Path(out_dir) if out_dir is not None else Path("results") / problem.name
    for k, panel in enumerate(problem.panels):
        if panel["plot"] in PROFILES:
            raise InputError(
                f"panel[{k}] ({panel['plot']}) draws orbit profiles, which are not kept on disk; "
                "redraw it with flutter-track run"
            )
    records = _records(out)
    drawn = [i for panel in problem.panels for i in panel["analysis"]]
    tabled = [a.id for a in problem.analyses if a.kind in TABLED and a.id in records]
    results = saved_results(problem, out, list(dict.fromkeys(drawn + tabled)))
    figure = draw_problem_figure(problem, problem.panels, results, out)
    io.update_summary(out, plots=[figure.name])
    write_markdown(out, problem, results, list(records.values()))
    return figure


def saved_results(problem: ProblemFile, out: Path, ids: list[str]) -> dict[str, Any]:
    """The results of the analyses ``ids`` of ``problem`` rebuilt from the directory ``out``."""
    branches = {b.id: b for b in io.load_branches(out)}  # a missing or unreadable summary: InputError
    records = _records(out)
    results: dict[str, Any] = {}
    for name in ids:
        analysis = problem.analysis(name)
        record = records.get(name)
        if record is None or record.get("kind") != analysis.kind:
            raise _missing(out, name, analysis.kind)
        if analysis.kind not in REDRAWN:
            raise InputError(
                f"analysis {name!r}: a {analysis.kind} analysis is not kept whole on disk; "
                "redraw it with flutter-track run"
            )
        results[name] = _rebuilt(problem, analysis, records, out, branches)
    return results


def _records(out: Path) -> dict[str, dict[str, Any]]:
    """The analyses' records of ``out/summary.json`` by id; :class:`InputError` if it is unreadable."""
    missing, invalid = f"no {io.SUMMARY} in {out}", "not valid JSON ({})"
    summary = parsed_file(out / io.SUMMARY, json.loads, json.JSONDecodeError, missing, invalid)
    return {r["id"]: r for r in summary.get("analyses", [])}


def _rebuilt(
    problem: ProblemFile,
    analysis: Analysis,
    records: Mapping[str, Mapping[str, Any]],
    out: Path,
    branches: Mapping[int, Any],
) -> Any:
    """One analysis's result from its record, its arrays and the branches of the directory."""
    record = records[analysis.id]
    if analysis.kind in BRANCH_KINDS:
        return [branches[i] for i in record["branches"]]
    if analysis.kind == "profile":
        return None
    if analysis.kind == "classification":
        return json.loads((out / record["file"]).read_text())["records"]
    with np.load(out / record["arrays"]) as data:
        saved = {k: data[k] for k in data.files}
    if analysis.kind == "modes":
        return Modes(saved["eigenvalues"], saved["vectors"], tuple(problem.model.states))
    if analysis.kind == "map":
        curves = [
            Boundary(c["type"], saved[f"boundary{k}_x"], saved[f"boundary{k}_y"], saved[f"boundary{k}_omega"])
            for k, c in enumerate(record["boundaries"])
        ]
        grid = (record["x"], saved["x_values"], record["y"], saved["y_values"], saved["codes"])
        return StabilityMap(*grid, curves)
    region = UnsafeRegion.from_record(record)
    region.curves = [branches[i] for i in record.get("branches", [])]
    curves = {}
    for name in analysis.options["curves"]:
        if name not in records:
            raise _missing(out, name, "curve")
        curves[name] = [branches[i] for i in records[name]["branches"]]
    region.draw_outline(curves)
    return region


def _missing(out: Path, name: str, kind: str) -> InputError:
    return InputError(f"{out}: no saved result of analysis {name!r} ({kind}); run the problem first")
