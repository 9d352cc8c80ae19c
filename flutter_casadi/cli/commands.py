"""The ``flutter-track`` commands: each takes the parsed arguments, prints, writes and returns 0.

Each command checks its input before it imports the numerical stack (so that a bad name, value or
file is answered at once): module level here holds only what parsing and checking need.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..core import interrupt
from ..errors import FlutterError, InputError
from ..model.library import BUILTIN, load_model, smooth_model
from .arguments import (
    assignments,
    axis,
    over_values,
    overrides,
    parse_assignment,
    parse_vector,
    show_progress,
    state_vector,
)
from .texts import PROG


class Interrupted(Exception):
    """A signal stopped the command after what it had was written: the message says what and where."""


def _points_on_disk(out: Path) -> int:
    from ..studies import io

    try:
        summary, _ = io.read_results(out)
    except FlutterError:
        return 0
    return sum(b["n_points"] for b in summary["branches"])


def cmd_models(args: argparse.Namespace) -> int:
    names = args.names or list(BUILTIN)
    for k, name in enumerate(names):
        model = load_model(name)
        if k:
            print()
        print(f"{model.name}: {model.description or '(no description)'}")
        print(f"  states: {', '.join(model.states)}")
        if hasattr(model, "surfaces"):  # piecewise-smooth: its regions and switching surfaces
            surfaces = ", ".join(
                f"{s.name} {s.state} = {'+' if s.side > 0 else '-'}{s.offset}" for s in model.surfaces
            )
            print(f"  regions: {', '.join(r.name for r in model.regions)} (surfaces {surfaces})")
        print("  parameters (datum value, unit):")
        width = max(len(p) for p in model.params)
        for p, value in model.params.items():
            unit = model.units.get(p, "")
            if unit == "rad":
                unit += f" (= {math.degrees(value):.6g} deg)"
            print(f"    {p:<{width}}  {value:<14.10g}  {unit}".rstrip())
    return 0


def cmd_linear(args: argparse.Namespace) -> int:
    table = assignments(args.set)
    model = smooth_model(args.model, "linear")
    params = overrides(model, table)
    state = state_vector(model, args.state)
    import numpy as np

    from ..linear import modes
    from ..studies.report import format_table

    residual = np.max(np.abs(model(state, model.parameter_vector(params))))
    if residual > 1e-8:
        print(f"{PROG}: warning: the state is not an equilibrium (|f| = {residual:.3g})", file=sys.stderr)
    m = modes(model, params, state)
    rows = [["mode", "Re(lambda)", "Im(lambda)", "frequency", "damping", "dominant"]]
    for k, lam in enumerate(m.eigenvalues):
        numbers = [f"{lam.real:.8g}", f"{lam.imag:.8g}", f"{m.frequency[k]:.8g}", f"{m.damping[k]:.6g}"]
        rows.append([str(k), *numbers, m.dominant(k)])
    print(f"{model.name}: eigenvalues of the Jacobian (frequency |lambda| rad/s, damping -Re/|lambda|)")
    print(format_table(rows))
    return 0


def cmd_map(args: argparse.Namespace) -> int:
    table = assignments(args.set)
    (x, xlo, xhi), (y, ylo, yhi) = axis(args.x, "--x"), axis(args.y, "--y")
    if min(args.n) < 2:
        raise InputError(f"--n {args.n[0]} {args.n[1]}: need at least 2 values on each axis")
    model = smooth_model(args.model, "map")
    params = overrides(model, table)
    model.check_param(x)
    model.check_param(y)
    state = state_vector(model, args.state)
    import numpy as np

    from ..linear import stability_map
    from ..studies import io

    xs, ys = np.linspace(xlo, xhi, args.n[0]), np.linspace(ylo, yhi, args.n[1])
    smap = stability_map(model, x, xs, y, ys, params, state)
    names = {0: "stable", 1: "oscillatory", 2: "divergence", 3: "oscillatory+divergence"}
    counts = {names[c]: int(np.sum(smap.codes == c)) for c in names if np.any(smap.codes == c)}
    print(
        f"{model.name}: {x} in [{xlo:g}, {xhi:g}] x {y} in [{ylo:g}, {yhi:g}], grid {args.n[0]}x{args.n[1]}"
    )
    print("  grid points: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    for b in smap.boundaries:
        extent = f"{x} {b.x.min():.6g}..{b.x.max():.6g}, {y} {b.y.min():.6g}..{b.y.max():.6g}"
        print(f"  {b.type} boundary: {len(b.x)} points, {extent}")
    if args.output:
        from ..plot.linear import plot_stability_map
        from ..studies.problem_file import Analysis
        from ..studies.run import save_analysis

        out = Path(args.output)
        io.start_results(out, model, params, {"plots": ["map.png"]})
        record = save_analysis(out, model, Analysis("map", "map", params, {}), smap)
        io.update_summary(out, analyses=[record])
        plot_stability_map(smap).savefig(out / "map.png", dpi=150)
        print(f"wrote {out / io.SUMMARY}")
    return 0


CURVE_TYPES = ("HB", "LP")  # the special points --second continues in two parameters
ONE_PARAMETER = ("equilibrium", "periodic")  # branch kinds drawn in bifurcation.png (curves: curves.png)


def _check_continue(args: argparse.Namespace) -> tuple[list[float], list[float], dict[str, float]]:
    """The ``continue`` options that need no model checked (forms, ranges, the options' combinations);
    returns the ``--mark`` values of the parameter and of the period, and the ``--orbit-bound`` table."""
    lo, hi = args.range
    if not lo < hi:
        raise InputError(f"empty range --range {lo:g} {hi:g} for {args.param}: need LO < HI")
    if args.second is not None:
        if args.second == args.param:
            raise InputError(f"--second {args.second}: the second parameter must differ from --param")
        if args.second_range is None:
            raise InputError(f"--second {args.second} needs --second-range LO HI")
        if not args.second_range[0] < args.second_range[1]:
            raise InputError(f"empty range --second-range {args.second_range[0]:g} {args.second_range[1]:g}")
    elif args.second_range is not None:
        raise InputError("--second-range needs --second Q")
    marks, period_marks = [], []
    for text in args.mark or ():
        name, value = parse_assignment(text, "--mark")
        if name == "period" and args.periodic:
            period_marks.append(value)
        elif name == args.param:
            marks.append(value)
        else:
            raise InputError(
                f"--mark {text!r}: marks are values of the continued parameter {args.param!r} "
                "(or, with --periodic, of the period: --mark period=T)"
            )
    if args.mesh_tol < 0:
        raise InputError(f"--mesh-tol {args.mesh_tol:g}: must be >= 0")
    if args.ntst < 2 or not 1 <= args.ncol <= 7:
        raise InputError(f"--ntst {args.ntst} --ncol {args.ncol}: need NTST >= 2 and 1 <= NCOL <= 7")
    if args.state_bound is not None and not args.state_bound > 0:
        raise InputError(f"--state-bound {args.state_bound:g}: must be positive")
    if args.scale == "log" and not lo > 0:
        raise InputError(f"--scale log needs a positive range of {args.param}, not --range {lo:g} {hi:g}")
    orbit_bounds = {}
    for text in args.orbit_bound or ():
        name, bound = parse_assignment(text, "--orbit-bound")
        if not args.periodic or not bound > 0:
            raise InputError(f"--orbit-bound {text!r}: needs --periodic and a positive bound")
        orbit_bounds[name] = bound
    return marks, period_marks, orbit_bounds


def cmd_continue(args: argparse.Namespace) -> int:
    marks, period_marks, orbit_bounds = _check_continue(args)
    table = assignments(args.set)
    model = smooth_model(args.model, "continue")
    params = overrides(model, table)
    model.check_param(args.param)
    lo, hi = args.range
    p0 = params.get(args.param, model.params[args.param])
    if not lo <= p0 <= hi:
        raise InputError(
            f"the start value {args.param} = {p0:g} (its --set value or datum) is outside the range "
            f"--range {lo:g} {hi:g}"
        )
    if args.second is not None:
        model.check_param(args.second)
    starts = [parse_vector(s, "--start", model.n_states, model.states) for s in args.start or ()]
    show = args.show.split(",") if args.show else None
    for name in show or ():
        model.state_index(name)
    for name in orbit_bounds:
        model.state_index(name)
    from ..core.curves import CurvePlane
    from ..studies import io
    from ..studies.analyses import run_continuation, run_curves
    from ..studies.report import format_table, special_point_rows

    if args.output:  # a second to load: first, so that a stop draws what exists at once
        from ..plot.branches import plot_bifurcation
    branches = []
    with interrupt.partial():  # a signal ends the computation (and its report); what exists is written
        branches += run_continuation(
            model, args.param, lo, hi, params, starts, marks, periodic=args.periodic,
            progress=show_progress(), mesh=(args.ntst, args.ncol), mesh_tol=args.mesh_tol or None,
            orbit_bounds=orbit_bounds or None, switch_cycles=args.switch_cycles,
            period_doubling=args.period_doubling, period_marks=period_marks, state_bound=args.state_bound,
            scale=args.scale,
        )  # fmt: skip
        what = "equilibria and periodic orbits" if args.periodic else "equilibria"
        print(f"{model.name}: {what} in {args.param} over [{lo:g}, {hi:g}]")
        print(format_table(special_point_rows(branches, args.param, show)))
        if args.second is not None and not interrupt.stopping(branches):
            plane = CurvePlane((args.param, args.second), ((lo, hi), tuple(args.second_range)))
            found = run_curves(
                model, branches, CURVE_TYPES, plane, progress=show_progress(), first_id=len(branches)
            )
            branches += found
            print(f"\ncurves in ({args.param}, {args.second}) from every located {'/'.join(CURVE_TYPES)}")
            if found:
                print(format_table(special_point_rows(found, args.param, show, second=args.second)))
            else:
                print("(no located HB or LP point to continue)")
        for b in branches:
            print(f"branch {b.id}: {b.n_points} points; {b.stop_reason or 'done'}")
    if args.output:
        out = Path(args.output)

        def write(stopped: bool) -> None:
            one = [b for b in branches if b.kind in ONE_PARAMETER]
            two = [b for b in branches if b.kind not in ONE_PARAMETER]
            plots = (["bifurcation.png"] if one else []) + (["curves.png"] if two else [])
            mark = {"interrupted": True} if stopped else None
            io.write_results(branches, model, params, out, plots=plots, extra=mark)
            if one:
                ax = plot_bifurcation(one, args.param, (show or list(model.states))[0])
                ax.figure.savefig(out / "bifurcation.png", dpi=150)
            if two:
                ax = plot_bifurcation(two, args.param, args.second)
                ax.figure.savefig(out / "curves.png", dpi=150)

        interrupt.keep(write, interrupt.stopping(branches))
        print(f"wrote {out / io.SUMMARY}")
    if interrupt.stopping(branches):
        n = sum(b.n_points for b in branches)
        where = f"in {args.output}" if args.output else "(nothing written: no -o DIR)"
        raise Interrupted(f"interrupted; kept {n} points {where}")
    return 0


def cmd_codegen(args: argparse.Namespace) -> int:
    from ..core import codegen

    print(codegen.command(args.model, args.output))
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from ..studies.problem_file import load_problem_file

    problem = load_problem_file(args.problem)  # a bad file is answered before the numerics load
    from ..studies import io
    from ..studies.run import run_problem

    out = Path(args.output) if args.output else Path("results") / problem.name
    result = run_problem(problem, out, progress=show_progress())
    if result.interrupted:
        raise Interrupted(f"interrupted; kept {_points_on_disk(out)} points in {out}")
    print(f"{result.problem.title}: wrote {out / io.SUMMARY}, {result.figure}, {out / 'summary.md'}")
    print((out / "summary.md").read_text())
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from ..studies.problem_file import load_problem_file

    problem = load_problem_file(args.problem)
    from ..studies.replot import replot

    figure = replot(problem, args.output)
    print(f"{problem.title}: wrote {figure} and {figure.with_name('summary.md')}")
    return 0


def cmd_study(args: argparse.Namespace) -> int:
    over = over_values(args.over)
    if args.scheduler is not None and args.executor not in (None, "dask"):
        raise InputError(f"--scheduler runs the study on Dask, not --executor {args.executor}")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers {args.workers}: need at least 1")
    from ..studies.problem_file import load_problem_file

    problem = load_problem_file(args.problem)  # a bad file is answered before the numerics load
    from ..studies.grid import DONE, load_study

    study = load_study(problem, over, args.output, args.analysis)
    from ..studies import io
    from ..studies.report import format_table

    results = study.run(
        executor=args.executor or "process",
        scheduler=args.scheduler,
        workers=args.workers,
        progress=show_progress(),
        retry_failed=args.retry_failed,
    )
    n = len(study.jobs)
    if results.interrupted:
        kept = sum(r["status"] in DONE for r in results.records.values())
        raise Interrupted(
            f"interrupted; kept {kept} of {n} jobs in {study.out_dir} (the same command does the rest)"
        )
    names = list(study.jobs[0].params)
    rows = [[*names, "BR", "TY", "at", "omega"]]
    for b in results.summary["branches"]:
        for sp in b["special_points"]:
            if sp["type"] != "EP":
                at = ", ".join(f"{q}={sp['params'][q]:.10g}" for q in b["parameters"])
                omega = f"{sp['omega']:.8g}" if sp.get("omega") is not None else ""
                values = [f"{b['job_params'][q]:.6g}" for q in names]
                rows.append([*values, str(b["id"]), sp["type"], at, omega])
    now = len(results.computed)
    print(f"{study.out_dir}: {n} jobs ({now} run now, {n - now} from disk)")
    print(format_table(rows) if len(rows) > 1 else "(no special points)")
    for job in results.failed:
        record = results.records[job.key]
        print(f"job {job.label}: {record['status']}: {record['reason']}")
    if results.failed:
        print(f"{PROG}: warning: {len(results.failed)} of {n} jobs did not finish", file=sys.stderr)
    print(f"wrote {study.out_dir / io.SUMMARY}")
    return 0
