"""What each analysis kind of a problem file computes: equilibria with their cycles, two-parameter
curves, simulations, and the linear analyses, from the options the schema checked.

:func:`run_continuation` (the ``continue`` command's computation too) gives the equilibrium branches
of every start, without the retraced ones, and with ``periodic`` the cycle families; :func:`run_curves`
continues the located special points in two parameters; :func:`run_segmented` gives the families
of segmented orbits of a piecewise-smooth model; :func:`run_analysis` dispatches one analysis.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from .. import linear
from ..core import interrupt
from ..core.branch import Branch, SpecialPoint
from ..core.continuation import Settings
from ..core.curves import CurvePlane
from ..core.scales import to_internal
from ..model.library import load_model
from ..model.ode import Model
from ..periodic.collocation.mesh import MESH_TOL
from .problem_file import Analysis, ProblemFile
from .schema import BRANCH_KINDS

TRACED = ("HB", "LP", "BP", "LPC", "PD", "NS", "HOM")  # the special points an unsafe analysis traces


def branches_of(kind: str, result: Any) -> list[Branch]:
    """The branches of an analysis's result: a continuation's or a curve's, an unsafe region's
    traced curves; none of the other kinds."""
    if kind in BRANCH_KINDS:
        return list(result)
    return list(result.curves) if kind == "unsafe" else []


def settings_for(
    lo: float, hi: float, fields: Mapping[str, Any] | None, scale: str = "linear"
) -> Settings | None:
    """Settings from user fields over steps scaled to the range on the parameter's continuation scale;
    None (the engine's default) without fields. A ``ds_max`` of the user's is the largest step (no
    steps relative to the solution's size, unless ``relative_step`` is given too)."""
    if not fields:
        return None
    fields = {"relative_step": 0.0, **fields} if "ds_max" in fields else dict(fields)
    return Settings.for_span(to_internal(hi, scale) - to_internal(lo, scale), **fields)


def run_continuation(
    model: Model,
    param: str,
    lo: float,
    hi: float,
    params: Mapping[str, float] | None = None,
    starts: Sequence[Sequence[float]] = (),
    marks: Sequence[float] = (),
    switch: bool = True,
    periodic: bool = False,
    settings: Settings | None = None,
    progress: bool = False,
    first_id: int = 0,
    mesh: tuple[int, int] = (40, 4),
    mesh_tol: float | None = 1e-6,
    orbit_starts: Sequence[Mapping[str, Any]] = (),
    orbit_bounds: Mapping[str, float] | None = None,
    switch_cycles: bool = True,
    period_doubling: bool = False,
    period_marks: Sequence[float] = (),
    **options: Any,
) -> list[Branch]:
    """Equilibrium branches in ``param`` over ``[lo, hi]`` from each start (default: the origin).

    Branch ids run on from ``first_id`` (parents renumbered to match). With ``periodic`` the periodic
    orbits from every Hopf point follow (:func:`~flutter_casadi.periodic.families.periodic_branches`),
    on collocation meshes of ``mesh = (NTST, NCOL)`` (adapted as they go to the estimated error
    ``mesh_tol``; None keeps NTST), and the families through the orbits simulations from
    ``orbit_starts`` settle on (:func:`~flutter_casadi.periodic.families.simulated_family`), on the
    scale of ``param`` (``options["scale"]``), each ending where an orbit passes ``orbit_bounds``;
    with ``switch_cycles`` also the families crossing them at their BPC points, with
    ``period_doubling`` those born at their PD points; ``period_marks``: periods labelled UZ on them.
    ``options`` go to :func:`~flutter_casadi.equilibria.diagram.equilibrium_branches` (``mirror``,
    ``scale``, ``state_bound``).
    """
    from ..equilibria.diagram import equilibrium_branches

    branches: list[Branch] = []
    with interrupt.partial():  # a signal between starts keeps the branches traced
        for start in starts or [None]:
            found = equilibrium_branches(
                model,
                param,
                lo,
                hi,
                params=params,
                start=start,
                marks=marks,
                settings=settings,
                switch=switch,
                progress=progress,
                **options,
            )
            offset = first_id + len(branches)
            for b in found:
                b.id += offset
                if b.parent is not None:
                    b.parent = (b.parent[0] + offset, b.parent[1])
            branches += found
            if interrupt.stopping(found):
                return branches
    if interrupt.stopping(branches):
        return branches
    branches = _unique(branches, first_id)
    if periodic:
        from ..periodic import periodic_branches

        found = periodic_branches(
            model, branches, param, lo, hi, params=params, marks=marks, settings=settings, progress=progress,
            ntst=mesh[0], ncol=mesh[1], orbit_starts=orbit_starts, scale=options.get("scale", "linear"),
            state_bounds=orbit_bounds, switch_cycles=switch_cycles, mesh_tol=mesh_tol,
            period_doubling=period_doubling, period_marks=period_marks,
        )  # fmt: skip
        for k, b in enumerate(found):
            b.id = first_id + len(branches) + k
        branches += found
    return branches


def _unique(branches: list[Branch], first_id: int) -> list[Branch]:
    """Drop a branch that retraces an earlier one (two starts on one branch, a mirror of a mirror)."""
    kept: list[Branch] = []
    for b in branches:
        if not any(_same_branch(b, k) for k in kept):
            kept.append(b)
    renumber = {b.id: first_id + k for k, b in enumerate(kept)}
    for b in kept:
        b.id = renumber[b.id]
        if b.parent is not None:
            b.parent = (renumber.get(b.parent[0], b.parent[0]), b.parent[1])
    return kept


def _same_branch(a: Branch, b: Branch) -> bool:
    """Whether every point of ``a`` lies on ``b``'s polyline, to 1e-7 of the unknowns' scale (a branch
    traced twice, from two starts or as the mirror of a mirror, has the same points to rounding)."""
    if a.kind != b.kind or a.n_points < 3 or b.n_points < 2:  # a branch that failed to start is kept
        return False
    pb = np.array([p.u for p in b.points])
    scale = 1e-7 * (1 + np.abs(pb).max())
    return all(_polyline_distance(pb, p.u) <= scale for p in a.points[:: max(1, a.n_points // 10)])


def _polyline_distance(points: np.ndarray, x: np.ndarray) -> float:
    """Distance from ``x`` to the polyline through ``points`` (rows)."""
    a, b = points[:-1], points[1:]
    along = np.einsum("ij,ij->i", x - a, b - a) / np.maximum(np.einsum("ij,ij->i", b - a, b - a), 1e-300)
    nearest = a + np.clip(along, 0, 1)[:, None] * (b - a)
    return float(np.min(np.linalg.norm(nearest - x, axis=1)))


def run_curves(
    model: Model,
    branches: Sequence[Branch],
    types: Sequence[str],
    plane: CurvePlane,
    settings: Settings | None = None,
    progress: bool = False,
    first_id: int = 0,
    within: tuple[float, float] | None = None,
    adapt_every: int = 0,
    mesh_tol: float | None = MESH_TOL,
) -> list[Branch]:
    """Every located special point of ``types`` on ``branches`` continued in ``plane``.

    HB, LP, BP give :func:`~flutter_casadi.equilibria.curves.bifurcation_curve`, LPC, PD, NS and
    HOM :func:`~flutter_casadi.periodic.curves.cycle_bifurcation_curve` (an unlocated fold starts
    from the computed orbit beside it, see :func:`_fold_start`).
    ``within = (LO, HI)`` keeps only the points whose first parameter lies in it; ``adapt_every``: steps
    between mesh adaptations on LPC and HOM curves (0: the point's mesh throughout), ``mesh_tol`` the
    estimated orbit error that each adaptation's NTST meets on curves of cycle bifurcations (None: kept).
    Points that lie on a curve already computed (a mirrored branch's twin, say) are skipped.
    """
    from ..equilibria.curves import bifurcation_curve

    free = plane.free
    found: list[Branch] = []
    points = [(b, sp) for b in branches for sp in b.special]
    with interrupt.partial():  # a signal between curves keeps those traced
        for b, sp in points:
            if interrupt.stopping(found):
                return found
            if sp.type not in types or not (sp.data.get("located") or sp.type in ("LPC", "HOM")):
                continue
            if within is not None and not within[0] <= sp.params[free[0]] <= within[1]:
                continue
            if any(_on_curve(sp, c, free) for c in found):
                continue
            if sp.type in ("LPC", "PD", "NS", "HOM"):
                from ..periodic.curves import cycle_bifurcation_curve

                start = sp if sp.data.get("located") or sp.type != "LPC" else _fold_start(b, sp)
                curve = cycle_bifurcation_curve(
                    model, b, start, plane, settings, progress, adapt_every, mesh_tol
                )
            else:
                curve = bifurcation_curve(model, sp, plane, settings, progress)
            curve.id, curve.parent = first_id + len(found), (b.id, b.special.index(sp))
            found.append(curve)
    return found


def _fold_start(branch: Branch, sp: SpecialPoint) -> SpecialPoint:
    """An unlocated fold of cycles as the computed orbit of ``branch`` nearest it in the parameter.

    Location can fail where the mesh was adapted between the two bracketing orbits; the event then
    keeps the predictor's guess, which is no orbit. Its neighbours are, and the fold-of-cycles
    system corrects either onto the fold.
    """
    param = branch.parameters[0]
    near = [k for k in (sp.index - 1, sp.index + 1) if 0 <= k < branch.n_points]
    k = min(near, key=lambda k: abs(branch.points[k].values[param] - sp.params[param]))
    point = branch.points[k]
    params = {**sp.params, param: point.values[param]}
    state = np.array(point.u[: len(branch.state_names)])  # the orbit at t = 0
    return SpecialPoint("LPC", k, params, state, sp.data, point.u)


def _on_curve(sp, curve: Branch, free: Sequence[str]) -> bool:
    """Whether the special point lies on the polyline of a curve already computed (to 1e-3 of each
    coordinate's extent)."""
    if curve.kind != sp.type or curve.n_points < 2:
        return False
    cycle = sp.type in ("LPC", "PD", "NS", "HOM")  # cycles told apart by their period, equilibria by state
    here = np.array([*(sp.params[f] for f in free), *([sp.data["period"]] if cycle else np.ravel(sp.state))])
    keys = [*free, *(["period"] if cycle else curve.state_names)]
    pts = np.array([[p.values[k] for k in keys] for p in curve.points])
    scale = np.ptp(pts, axis=0) + np.abs(here) + 1e-12  # per coordinate: K_p may span decades
    return _polyline_distance(pts / scale, here / scale) < 1e-3


def run_analysis(
    problem: ProblemFile,
    analysis: Analysis,
    progress: bool = False,
    first_id: int = 0,
    results: Mapping[str, Any] | None = None,
) -> Any:
    """The result of one analysis: Modes, Sweep, StabilityMap, a list of Branch (continuation, curve,
    segmented), a simulation's Trajectory, a classification's records, an UnsafeRegion, or None
    (profile).

    ``results`` holds the earlier analyses' results by id (a curve analysis continues the special
    points of its source's branches).
    """
    results = results or {}
    model, o, p = problem.model, analysis.options, analysis.params
    if analysis.kind == "profile":
        return None
    if analysis.kind == "modes":
        return linear.modes(model, p, o["state"])
    if analysis.kind == "sweep":
        return linear.sweep(model, o["param"], np.linspace(*o["range"], o["n"]), p, o["state"])
    if analysis.kind == "map":
        model = _own_model(analysis, model)
        xs, ys = np.linspace(*o["x_range"], o["n"][0]), np.linspace(*o["y_range"], o["n"][1])
        return linear.stability_map(model, o["x"], xs, o["y"], ys, p, o["state"])
    if analysis.kind == "simulate":
        return simulation(model, p, o)
    if analysis.kind == "classification":
        template = problem.analysis(o["simulation"])
        return classification(model, template.params, template.options, o["param"], o["values"])
    if analysis.kind == "unsafe":
        return run_unsafe(problem, analysis, progress, results, first_id)
    lo, hi = o["range"]
    if analysis.kind == "segmented":
        return run_segmented(problem, analysis, first_id)
    if analysis.kind == "curve":
        source = problem.analysis(o["source"])
        free, ranges = (source.options["param"], o["second"]), (o["range"], o["second_range"])
        return run_curves(
            _own_model(source, model),
            results[o["source"]],
            o["points"],
            CurvePlane(free, ranges, o["scales"], o["marks"]),
            Settings(**o["settings"]) if o["settings"] else None,
            progress,
            first_id,
            o["within"],
            o["adapt_every"],
            source.options["mesh_tol"] or None,  # the source's meshes' tolerance
        )
    return run_continuation(
        _own_model(analysis, model),
        o["param"],
        lo,
        hi,
        p,
        o["start"] or (),
        o["marks"],
        o["switch"],
        o["periodic"],
        settings_for(lo, hi, o["settings"], o["scale"]),
        progress,
        first_id,
        mesh=(o["ntst"], o["ncol"]),
        mesh_tol=o["mesh_tol"] or None,
        orbit_starts=o["periodic_start"],
        orbit_bounds=o["orbit_bounds"],
        switch_cycles=o["switch_cycles"],
        period_doubling=o["period_doubling"],
        period_marks=o["period_marks"],
        mirror=o["mirror"],
        scale=o["scale"],
        state_bound=o["state_bound"],
    )


def _own_model(analysis: Analysis, model: Model) -> Model:
    """The model an analysis names (``model = NAME``: a map's or a continuation's own), else ``model``."""
    name = analysis.options.get("model")
    return load_model(name) if name else model


def run_segmented(problem: ProblemFile, analysis: Analysis, first_id: int = 0) -> list[Branch]:
    """A segmented analysis: the families of hybrid periodic orbits through the orbits its starts'
    simulations settle on, and with ``switch`` those past their grazings
    (:func:`~flutter_casadi.periodic.segmented_families.segmented_branches`); ids from ``first_id``."""
    from ..periodic.segmented_families import segmented_branches

    o = analysis.options
    lo, hi = o["range"]
    branches = segmented_branches(
        problem.model, o["param"], (lo, hi), analysis.params, o["start"], o["switch"],
        settings_for(lo, hi, o["settings"]), o["intervals"], o["ncol"],
    )  # fmt: skip
    for b in branches:
        b.id += first_id
        if b.parent is not None:
            b.parent = (b.parent[0] + first_id, b.parent[1])
    return branches


def run_unsafe(
    problem: ProblemFile,
    analysis: Analysis,
    progress: bool = False,
    results: Mapping[str, Any] | None = None,
    first_id: int = 0,
) -> Any:
    """An unsafe analysis: the :class:`~.unsafe.UnsafeRegion` from its source's diagram at each of its
    values of the second parameter (the source's own result where the value is the source's own).

    Each diagram is the source continuation with the second parameter set, and with the parameters
    the unsafe analysis sets beyond the file's (e/d, say) on top of the source's. With ``trace``
    the special points ending the unsafe intervals of the source's own diagram are continued in the
    two parameters (:func:`traced_curves`, ids from ``first_id``). The region's outline follows
    those curves and the curves of the earlier curve analyses its ``curves`` names.
    """
    from .unsafe import unsafe_region

    o, source = analysis.options, problem.analysis(analysis.options["source"])
    own = {k: v for k, v in analysis.params.items() if v not in (problem.params.get(k), source.params.get(k))}
    base = {**source.params, **own}
    second = o["second"]
    done = (results or {}).get(source.id) if not own else None
    model = _own_model(source, problem.model)
    at = base.get(second, model.params[second])
    kept = {at: done} if done is not None else {}

    def diagram(value: float) -> list[Branch]:
        if value not in kept:
            branches = run_analysis(problem, replace(source, params={**base, second: value}), progress)
            if value != at:
                return branches
            kept[value] = branches
        return kept[value]

    region = unsafe_region(diagram, o["values"], source.options["param"], second, o["amplitude"], progress)
    if o["trace"] and not region.interrupted:
        region.curves = traced_curves(model, source, diagram(at), region, progress, first_id)
    region.draw_outline({name: (results or {}).get(name, []) for name in o["curves"]})
    return region


def traced_curves(
    model: Model, source: Analysis, branches: Sequence[Branch], region: Any, progress: bool, first_id: int
) -> list[Branch]:
    """The special points that end an unsafe interval on ``branches`` (the source's own diagram, at
    its own value of the second parameter) continued in (param, second) by :func:`run_curves`: the
    first parameter over the source's range, the second over the region's values and a tenth of
    their span beyond, UZ at each value."""
    from .unsafe import region_slice

    param, second = region.param, region.second
    value = float(branches[0].params[second]) if branches else float("nan")
    ends = {
        x for lo, hi in region_slice(branches, param, value, region.amplitude).intervals for x in (lo, hi)
    }

    def ending(sp: SpecialPoint) -> bool:
        return any(abs(sp.params[param] - x) <= 1e-9 * (1 + abs(x)) for x in ends)

    ending_only = [replace(b, special=[sp for sp in b.special if ending(sp)]) for b in branches]
    values = region.values
    margin = 0.1 * (np.ptp(values) or abs(values[0]) or 1.0)
    plane = CurvePlane(
        (param, second),
        (tuple(source.options["range"]), (values.min() - margin, values.max() + margin)),
        (source.options["scale"], "linear"),
        tuple(values),
    )
    mesh_tol = source.options["mesh_tol"] or None
    return run_curves(model, ending_only, TRACED, plane, None, progress, first_id, mesh_tol=mesh_tol)


def simulation(model: Model, params: Mapping[str, float], o: Mapping[str, Any]) -> Any:
    """A simulate analysis: samples and section crossings after ``o["transient"]``; with
    ``o["lyapunov"]``, from the integration that gives the largest Lyapunov exponent (on CVODES),
    with the exponent and the motion's type in ``derived``."""
    from ..simulation.integrate import Section, simulate
    from ..simulation.lyapunov import classify_motion, largest_lyapunov_exponent

    section = Section(**o["section"]) if o["section"] else None
    times = np.linspace(o["transient"], o["t_end"], o["n"])
    span, tolerances = (0.0, o["t_end"]), (o["rtol"], o["atol"])
    if not o["lyapunov"]:
        run = simulate(model, params, o["start"], span, times, section, o["method"], *tolerances,
                       grid_step=o["grid_step"])  # fmt: skip
        keep = run.t_cross >= o["transient"]
        run.t_cross, run.y_cross = run.t_cross[keep], run.y_cross[keep]
        return run
    method = "cvodes-bdf" if o["method"] in ("Radau", "BDF", "LSODA", "cvodes-bdf") else "cvodes"
    estimate = largest_lyapunov_exponent(
        model, params, o["start"], o["t_end"], o["transient"], o["lyapunov_interval"], method, *tolerances,
        section=section, t_eval=times, grid_step=o["grid_step"],
    )  # fmt: skip
    run = estimate.trajectory
    run.derived["lyapunov"] = estimate
    if section is not None:
        run.derived["motion"] = classify_motion(run.y_cross, np.ptp(run.y, axis=0), estimate)
    return run


def classification(
    model: Model, params: Mapping[str, float], o: Mapping[str, Any], param: str, values: Sequence[float]
) -> list[dict[str, Any]]:
    """The simulate analysis of options ``o`` (with a section and ``lyapunov``) at ``params`` with
    ``param`` at each of ``values``, each motion classified
    (:func:`~flutter_casadi.simulation.lyapunov.classify_motion`).

    One record a value: ``{param: value, **Motion.as_dict(), "halves": [the two half-run exponents],
    "max_abs": {state: max |y| after the transient}}``, or ``{param: value, "kind": "failed",
    "reason"}`` where the integration failed. A signal stops it between values with the records so far.
    """
    from ..errors import FlutterError

    records: list[dict[str, Any]] = []
    with interrupt.partial():
        for value in values:
            try:
                run = simulation(model, {**params, param: float(value)}, o)
            except FlutterError as exc:
                records.append({param: float(value), "kind": "failed", "reason": str(exc)})
                continue
            motion, estimate = run.derived["motion"], run.derived["lyapunov"]
            peak = np.max(np.abs(run.y), axis=0)
            records.append({
                param: float(value), **motion.as_dict(), "halves": [float(h) for h in estimate.halves],
                "max_abs": {name: float(v) for name, v in zip(model.states, peak, strict=True)},
            })  # fmt: skip
            if interrupt.stopping():
                break
    return records
