"""Special points as tables: AUTO-style rows for the terminal and ``summary.md`` of a problem file."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.branch import Branch
from .problem_file import Analysis, ProblemFile
from .schema import BRANCH_KINDS


def _second(analysis: Analysis) -> str | None:
    return analysis.options.get("second") if analysis.kind == "curve" else None


def special_point_rows(
    branches: Sequence[Branch], param: str, show: Sequence[str] | None = None, second: str | None = None
) -> list[list[str]]:
    """One row per special point, AUTO-style: branch, point, type, ``param``, states, omega/period.

    ``show`` picks the state columns (default: up to the first four states); ``second`` adds the
    second parameter of two-parameter curves. Row 0 is the header.
    """
    names = list(branches[0].state_names) if branches else []
    show = list(show) if show is not None else names[:4]
    params = [param, second] if second else [param]
    header = ["BR", "PT", "TY", *params, *show, "omega/period", "stable"]
    rows = [header]
    for b in branches:
        for sp in b.special:
            state = np.ravel(sp.state)
            values = [f"{state[names.index(s)]:.10g}" if s in names else "" for s in show]
            if "omega" in sp.data:
                extra = f"omega={sp.data['omega']:.8g}"
            elif "period" in sp.data:
                extra = f"T={sp.data['period']:.8g}"
            else:
                extra = ""
            stable = {True: "yes", False: "no"}.get(sp.data.get("stable"), "")
            pvalues = [f"{sp.params[q]:.10g}" for q in params]
            rows.append([str(b.id), str(sp.index), sp.type, *pvalues, *values, extra, stable])
    return rows


def format_table(rows: Sequence[Sequence[str]], markdown: bool = False) -> str:
    """Rows (header first) as aligned text, or as a Markdown table."""
    if markdown:
        lines = ["| " + " | ".join(r) + " |" for r in rows]
        lines.insert(1, "|" + "---|" * len(rows[0]))
        return "\n".join(lines)
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows)


def write_markdown(
    out: Path, problem: ProblemFile, results: Mapping[str, Any], records: Sequence[Mapping[str, Any]]
) -> Path:
    """``out/summary.md``: per continuation analysis, its special points; per unsafe analysis, its
    intervals (both from ``results``); per sweep, its crossings, per simulation, its Lyapunov
    exponent and motion (both from the saved ``records``)."""
    saved = {r["id"]: r for r in records}
    lines = [f"# {problem.title}", "", f"Problem file `{problem.path}`, model `{problem.model.name}`.", ""]
    for analysis in problem.analyses:
        result = results.get(analysis.id)
        if analysis.kind in BRANCH_KINDS and result is not None:
            if analysis.kind == "curve":
                source = problem.analysis(analysis.options["source"]).options["param"]
                param, what = source, f"curves in ({source}, {analysis.options['second']})"
            elif analysis.kind == "segmented":
                param = analysis.options["param"]
                what = f"segmented (hybrid) periodic orbits in {param}"
            else:
                param, what = analysis.options["param"], f"equilibria in {analysis.options['param']}"
            lines += branch_lines(f"{analysis.id}: {what}", result, param, _second(analysis))
        elif analysis.kind == "unsafe" and result is not None:
            lines += unsafe_lines(analysis, result)
            if result.curves:
                what = f"{analysis.id}: the curves it traced in ({result.param}, {result.second})"
                lines += branch_lines(what, result.curves, result.param, result.second)
        elif analysis.kind == "sweep" and analysis.id in saved:
            lines += sweep_lines(analysis, saved[analysis.id])
        elif analysis.kind == "simulate" and analysis.id in saved:
            lines += simulation_lines(analysis, saved[analysis.id])
    path = out / "summary.md"
    path.write_text("\n".join(lines))
    return path


def branch_lines(title: str, branches: Sequence[Branch], param: str, second: str | None) -> list[str]:
    """A section of branches: their special points as a table, then each branch's length and ends."""
    table = format_table(special_point_rows(branches, param, second=second), markdown=True)
    ends = [f"- branch {b.id}: {b.n_points} points, {b.stop_reason or 'done'}" for b in branches]
    return [f"## {title}", "", table, "", *ends, ""]


def unsafe_lines(analysis: Analysis, region: Any) -> list[str]:
    """An unsafe region as a markdown table: per value of the second parameter, the linear and
    outer boundaries, the unsafe intervals with their largest amplitudes (also in degrees), the
    folds of cycles and the homoclinic values; then how the outer boundary runs between the
    slices and the diagrams that failed."""
    p, q, a = region.param, region.second, region.amplitude
    lines = [f"## {analysis.id}: unsafe region in ({p}, {q}), from {len(region.slices)} diagrams in {p}", ""]
    rows = [[q, "linear", "outer", f"unsafe {p} intervals", f"max |{a}| (deg)", "LPC", "HOM"]]
    for s in region.slices:
        spans = ", ".join(f"[{lo:.6g}, {hi:.6g}]" for lo, hi in s.intervals) or "none"
        sizes = ", ".join(f"{x:.4g} ({np.degrees(x):.3g})" for x in s.amplitudes)
        cells = [f"{s.linear:.6g}", f"{s.outer:.6g}", spans, sizes]
        rows.append([f"{s.value:.6g}", *cells, _values(s.folds), _values(s.homoclinic)])
    lines += [format_table(rows, markdown=True), ""]
    edges = region.outline.edges if region.outline is not None else []
    lines += [f"- outer boundary, {q} from {lo:.6g} to {hi:.6g}: {how}" for lo, hi, how in edges]
    lines += [f"- {q} = {s.value:.6g}: {s.error}" for s in region.slices if s.error]
    return lines + (["- interrupted", ""] if region.interrupted else [""])


def sweep_lines(analysis: Analysis, record: Mapping[str, Any]) -> list[str]:
    """A sweep's eigenvalue crossings as a markdown table, from its saved record."""
    rows = [["type", record["param"], "omega", "mode"]]
    rows += [[c["type"], f"{c['value']:.10g}", f"{c['omega']:.8g}", c["mode"]] for c in record["crossings"]]
    title = f"## {analysis.id}: eigenvalue crossings in {record['param']}"
    return [title, "", format_table(rows, markdown=True), ""]


def simulation_lines(analysis: Analysis, record: Mapping[str, Any]) -> list[str]:
    """A simulation's largest Lyapunov exponent and its motion, from its saved record (none: no lines)."""
    estimate, motion = record.get("lyapunov"), record.get("motion")
    if estimate is None and motion is None:
        return []
    lines = [f"## {analysis.id}: simulation, {analysis.options['t_end']:g} time units", ""]
    if estimate is not None:
        (first, second), resolution = estimate["halves"], estimate["resolution"]
        lines.append(f"- largest Lyapunov exponent {estimate['exponent']:.4g} "
                     f"(halves {first:.4g}, {second:.4g}; resolution {resolution:.2g})")  # fmt: skip
    if motion is not None:
        points = f"{motion['section_points']} distinct of {motion['crossings']} section points"
        lines.append(f"- motion: {motion['kind']} ({points})")
    return [*lines, ""]


def _values(xs: Sequence[float]) -> str:
    return ", ".join(f"{x:.6g}" for x in xs)
