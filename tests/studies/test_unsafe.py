"""The unsafe region: interval algebra, the region of the Bautin normal form against its closed form,
its folds on the two-parameter fold curve, simulations either side of its boundary; and (slow) the
basic freeplay model's region at five K_psi against its F1' curve and simulations, and its
diagrams' homoclinic values against the homoclinic curves."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import DATA, MODELS

from flutter_casadi.core.branch import Branch, Point, SpecialPoint
from flutter_casadi.model.library import load_model
from flutter_casadi.simulation.integrate import simulate
from flutter_casadi.studies.run import run_problem
from flutter_casadi.studies.unsafe import Slice, UnsafeRegion, difference, intersection, region_slice, union
from flutter_casadi.studies.unsafe_outline import outline

BETAS = [0.3, 0.45, 0.6, 0.75, 0.9]
BAUTIN = DATA / "bautin_unsafe.toml"


def test_interval_algebra():
    assert union([(2, 3), (0, 1), (0.5, 2)]) == [(0, 3)]
    assert intersection([(0, 2), (3, 5)], [(1, 4)]) == [(1, 2), (3, 4)]
    assert difference([(0, 5)], [(1, 2), (4, 6)]) == [(0, 1), (2, 4)]
    assert intersection([(0, 1)], [(1, 2)]) == []


def synthetic(kind: str, xs: list[float], stable: list[bool], special: dict[int, str], size: float = 0.0):
    """A branch in ``p`` with the given points' stability and special points (index -> type)."""
    values = [{"p": x, "max_y": size, "min_y": -size} for x in xs]
    points = [Point(np.zeros(1), v, s, np.zeros(0)) for v, s in zip(values, stable, strict=True)]
    marks = [SpecialPoint(t, k, {"p": xs[k]}, np.zeros(1)) for k, t in special.items()]
    return Branch(kind, ["p"], {}, ["y"], points, marks)


def test_a_stable_window_between_two_hopf_points_has_its_outer_boundary():
    """Equilibria stable on [1, 5] only (Hopf points at both ends, unstable to the range's ends 0 and
    10), a stable cycle on [1.2, 3] ending at a fold: unsafe [1.2, 3]; the window's upper end stands
    for the range's, so the outer boundary is 3 (safe beyond it up to 5) and the linear one 1."""
    xs = [0.0, 1.0, 2.0, 4.0, 5.0, 10.0]
    eq = synthetic("equilibrium", xs, [False, None, True, True, None, False], {1: "HB", 4: "HB"})
    cycle = synthetic("periodic", [1.2, 2.0, 3.0, 2.5], [True, True, None, False], {2: "LPC"}, 0.5)
    s = region_slice([eq, cycle], "p", 0.4, "y")
    assert s.intervals == [(1.2, 3.0)] and s.amplitudes == [0.5]
    assert s.equilibria == [(1.0, 5.0)] and s.end == 5.0
    assert (s.outer, s.linear) == (3.0, 1.0)


def test_a_stable_cycle_stopped_on_the_range_bound_reaches_the_range_end():
    """Equilibria stable from a Hopf point at 1 to the range's end 10; a stable cycle from its fold at
    2 whose family stopped on the bound p = 10 with its last point a hair short of it: the family goes
    on past the bound, so it is unsafe up to 10 and there is no outer boundary in the range. The same
    family stopped on its step limit there ends at its last point, and the safe rest is beyond it."""
    from flutter_casadi.core.branch import Stop, StopReason

    eq = synthetic("equilibrium", [0.0, 1.0, 5.0, 10.0], [False, None, True, True], {1: "HB"})
    for reason, outer in ((StopReason.RANGE_END, math.nan), (StopReason.MAX_STEPS, 9.999999)):
        cycle = synthetic("periodic", [2.0, 5.0, 9.999999], [None, True, True], {0: "LPC"}, 0.5)
        cycle.stops = [Stop(reason, "")]
        s = region_slice([eq, cycle], "p", 0.4, "y")
        assert s.intervals == [(2.0, 10.0 if math.isnan(outer) else outer)]
        assert s.outer == pytest.approx(outer, nan_ok=True) and s.linear == 1.0


def line(xs, ys, special: dict[int, str] | None = None) -> Branch:
    """A two-parameter curve in (p, q) through the given points, with special points (index -> type)."""
    points = [Point(np.zeros(1), {"p": x, "q": y}, None, np.zeros(0)) for x, y in zip(xs, ys, strict=True)]
    marks = [SpecialPoint(t, k, {"p": xs[k], "q": ys[k]}, np.zeros(1)) for k, t in (special or {}).items()]
    return Branch("curve", ["p", "q"], {}, ["y"], points, marks)


def test_outline_turns_from_one_curve_to_the_other_where_they_meet():
    """Outer ends at q = 0 on curve A (p = 1 + q) and at q = 2 on curve B (p = 3 - q): the outer
    boundary runs along A to their meeting point (2, 1), labelled LPNS, and along B from it; an end
    on no curve is joined straight."""
    region = UnsafeRegion(
        "p", "q", "y", [Slice(0.0, [(0.5, 1.0)], outer=1.0), Slice(2.0, [(0.5, 1.0)], outer=1.0)]
    )
    q = np.linspace(-0.5, 2.5, 31)
    a, b = line(1 + q[:21], q[:21], {15: "LPNS"}), line(3 - q[10:], q[10:], {5: "LPNS"})
    drawn = outline(region, {"A": [a], "B": [b]})
    ((_, _, how),) = drawn.edges
    assert how == "along A then B from (2, 1)"
    x, y = drawn.outer.T
    assert (x[0], y[0], x[-1], y[-1]) == (1.0, 0.0, 1.0, 2.0)
    assert x == pytest.approx(np.where(y <= 1, 1 + y, 3 - y), abs=1e-12) and 2.0 in x
    (polygon,) = drawn.polygons  # its left edge, p = 0.5, on no curve: straight
    assert polygon[:, 0].min() == 0.5 and polygon.max(axis=0)[0] == 2.0
    assert outline(region).edges == [(0.0, 2.0, "straight")]


slice_strategy = st.lists(
    st.tuples(
        st.lists(st.tuples(st.floats(0, 10), st.floats(0.01, 3)), max_size=3),  # (start, width)
        st.one_of(st.none(), st.floats(0, 13)),  # the outer value, or none
    ),
    min_size=1,
    max_size=6,
)


@given(slice_strategy)
@settings(max_examples=60, deadline=None)
def test_outline_without_curves_joins_the_slices_straight(table):
    """Without curves: one polygon per pair of overlapping intervals of neighbouring slices (their
    four ends) and a band per interval overlapping none; the outer boundary passes through every
    slice's outer value in order, broken (NaN) where a slice has none."""
    slices = []
    for k, (pieces, outer) in enumerate(table):
        intervals = union([(a, a + w) for a, w in pieces])
        slices.append(
            Slice(0.1 * k, intervals, [0.0] * len(intervals), outer=math.nan if outer is None else outer)
        )
    drawn = outline(UnsafeRegion("p", "q", "y", slices))
    ends = {(x, s.value) for s in slices for i in s.intervals for x in i}
    pairs = sum(
        1
        for a, b in zip(slices, slices[1:], strict=False)
        for i in a.intervals
        for j in b.intervals
        if j[0] <= i[1] and j[1] >= i[0]
    )
    quads = [p for p in drawn.polygons if {tuple(v) for v in p} <= ends]
    assert len(quads) == pairs and all(len(p) == 4 for p in drawn.polygons)
    x, y = drawn.outer.T if len(drawn.outer) else (np.zeros(0), np.zeros(0))
    finite = [(s.outer, s.value) for s in slices if np.isfinite(s.outer)]
    assert [(a, b) for a, b in zip(x, y, strict=True) if np.isfinite(a)] == finite
    assert all(how == "straight" for *_, how in drawn.edges)
    joined = sum(
        1 for a, b in zip(slices, slices[1:], strict=False) if np.isfinite(a.outer) and np.isfinite(b.outer)
    )
    assert len(drawn.edges) == joined


def marked(curve, param: str, second: str) -> dict[float, float]:
    """The UZ points of a two-parameter curve: ``{second: param}``."""
    return {round(sp.params[second], 12): sp.params[param] for sp in curve.special if sp.type == "UZ"}


def settled_amplitude(model, params, start, t_end: float, state: int = 0) -> float:
    """``max |y_state|`` over the last tenth of a simulation from ``start``."""
    run = simulate(model, params, start, (0.0, t_end), np.linspace(0.9 * t_end, t_end, 2001), method="cvodes")
    return float(np.max(np.abs(run.y[:, state])))


def test_bautin_region_is_the_closed_form(tmp_path):
    """mu in [-beta^2/4, 0] is unsafe (the stable cycle r^2 = (beta + sqrt(beta^2 + 4 mu)) / 2 beside
    the stable origin); the diagrams' folds lie on the LPC curve, and simulations from just inside
    settle on the cycle, from just outside decay."""
    result = run_problem(BAUTIN, tmp_path / "out")
    region = result.results["unsafe"]
    assert [s.value for s in region.slices] == BETAS
    for s in region.slices:
        fold = -(s.value**2) / 4
        assert len(s.intervals) == 1 and not s.error
        assert s.intervals[0] == pytest.approx((fold, 0.0), abs=1e-8)
        assert s.outer == pytest.approx(fold, abs=1e-8) and s.linear == pytest.approx(0.0, abs=1e-8)
        # at mu = 0, r^2 = beta: interpolated between the family's points, a fold's square root nearby
        assert s.amplitudes[0] == pytest.approx(math.sqrt(s.value), rel=2e-2)
    (curve,) = result.results["folds"]
    on_curve = marked(curve, "mu", "beta")
    for s in region.slices:
        assert on_curve[s.value] == pytest.approx(s.folds[0], abs=1e-6)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    record = next(a for a in summary["analyses"] if a["id"] == "unsafe")
    assert record["slices"][0]["intervals"][0] == pytest.approx([-(BETAS[0] ** 2) / 4, 0.0], abs=1e-8)
    arrays = np.load(tmp_path / "out" / record["arrays"])
    assert arrays["interval_lo"] == pytest.approx([-(b**2) / 4 for b in BETAS], abs=1e-8)
    # the outline follows the fold curve between the slices, which straight edges miss by 1.4e-3
    x, beta = arrays["outer_boundary"].T
    assert beta[0] == BETAS[0] and beta[-1] == BETAS[-1] and len(beta) > 4 * len(BETAS)
    assert x == pytest.approx(-(beta**2) / 4, abs=1e-9)
    assert [e[2] for e in region.outline.edges] == ["along folds"] * (len(BETAS) - 1)
    assert UnsafeRegion.from_record(record).outline.outer == pytest.approx(region.outline.outer)
    markdown = (tmp_path / "out" / "summary.md").read_text()
    assert "## unsafe" in markdown and "- outer boundary, beta from 0.3 to 0.45: along folds" in markdown
    model = load_model(f"{MODELS / 'normal_forms.py'}:bautin")
    for s in region.slices[::2]:
        start = [math.sqrt(s.value), 0.0]  # on the cycle's side of the unstable one
        for mu, inside in ((s.outer + 0.01, True), (s.outer - 0.01, False)):
            assert s.contains(mu) == inside
            size = settled_amplitude(model, {"mu": mu, "beta": s.value}, start, 200.0)
            assert (size > 0.1) == inside, (s.value, mu, size)


@pytest.mark.slow
def test_basic_freeplay_outer_boundary_is_F1(tmp_path):
    """At five K_psi the outer boundary of the unsafe region (the bowtie's outermost fold, from each
    one-parameter diagram) is the point of the two-parameter curve F1' at that K_psi, to 1e-6; from
    the fold's cycle a simulation just inside the boundary settles on the LCO, just outside decays."""
    result = run_problem(DATA / "fig14_unsafe_reduced.toml", tmp_path / "out")
    region = result.results["unsafe"]
    curves = result.results["F1"]
    on_curve = {k: v for c in curves for k, v in marked(c, "K_theta", "K_psi").items()}
    cycles = {round(sp.params["K_psi"], 12): sp.state for c in curves for sp in c.special if sp.type == "UZ"}
    assert sorted(on_curve) == pytest.approx([s.value for s in region.slices])
    model = load_model("basic-freeplay")
    for s in region.slices:
        # the fold's defining system and the branch's points beside it agree to discretisation (1e-7)
        assert not s.error and s.outer == pytest.approx(max(s.folds), abs=1e-6)
        assert s.outer == pytest.approx(on_curve[s.value], abs=1e-6), s.value
        params = {**result.problem.params, "K_psi": s.value}
        for k_theta, inside in ((s.outer - 0.003, True), (s.outer + 0.003, False)):
            assert s.contains(k_theta) == inside
            run = simulate(model, {**params, "K_theta": k_theta}, cycles[s.value], (0.0, 300.0),
                           np.linspace(270.0, 300.0, 3001), method="cvodes")  # fmt: skip
            assert (np.ptp(run.y[:, 0]) > 1e-3) == inside, (s.value, k_theta, np.ptp(run.y[:, 0]))


@pytest.mark.slow
def test_basic_freeplay_homoclinic_values_lie_on_the_homoclinic_curves(tmp_path):
    """At five K_psi over the unsafe region, every HOM value of the one-parameter diagram (the Hopf
    family and the bowtie end at the homoclinic orbit) that met the families' HOM test (its
    drift over the last doubling of the period within HOM_TOL) is the K_theta of a homoclinic curve
    at that K_psi, to 1e-6; one that did not (a family whose corrector failed on its approach) lies
    within its drift of it. The curves' accepted points, their period doubled where their estimated
    error exceeds the same tolerance, are within 1e-6 by that estimate, and the curves end on that
    tolerance or a bound, not on max steps; so are their UZ points (each graded at its value), and
    where both curves (the same homoclinic orbit, from either family's HOM) pass a K_psi their UZ
    points agree to 1e-6."""
    from flutter_casadi.periodic.problem import HOM_TOL

    result = run_problem(DATA / "fig14_homoclinic_reduced.toml", tmp_path / "out")
    region, curves = result.results["unsafe"], result.results["homoclinic"]
    on_curves = [marked(c, "K_theta", "K_psi") for c in curves]
    for c in curves:
        assert all(stop.reason.value in ("range_end", "tolerance") for stop in c.stops), c.stop_reason
        assert not np.any(c.arrays()["homoclinic_error"] > 1e-6)  # (NaN: its companion failed)
    shared = set(on_curves[0]) & set(on_curves[1])
    assert shared  # (the bowtie's curve ends on the tolerance near K_psi 0.196)
    for k in shared:
        assert on_curves[0][k] == pytest.approx(on_curves[1][k], abs=1e-6), k
    converged = 0
    for s in region.slices:
        assert s.homoclinic, s.value  # (both families' at most K_psi; at 0.17 one family's only)
        for value, drift in zip(s.homoclinic, s.homoclinic_error, strict=True):
            nearest = min(abs(value - marks[s.value]) for marks in on_curves if s.value in marks)
            if drift <= HOM_TOL * (1 + value):
                converged += 1
                assert nearest < 1e-6, (s.value, value, nearest)
            else:
                assert nearest < drift, (s.value, value, nearest, drift)
    assert converged >= len(region.slices)


def test_unsafe_region_over_a_study_grid(tmp_path):
    """On the study runner each job computes its own region; the study draws them on one panel and
    each job's region reads back from its summary.json as it was."""
    from flutter_casadi.studies.grid import load_study
    from flutter_casadi.studies.unsafe import UnsafeRegion

    study = load_study(BAUTIN, {"w": [1.0, 3.0]}, tmp_path / "study", analyses=["diagram", "folds", "unsafe"])
    results = study.run(executor="serial")
    assert all(r["status"] == "ok" for r in results.records.values())
    assert results.summary["plots"] == ["unsafe.png"] and (tmp_path / "study" / "unsafe.png").is_file()
    for job in results.jobs:
        summary = json.loads((tmp_path / "study" / "jobs" / job.key / "summary.json").read_text())
        region = UnsafeRegion.from_record(next(a for a in summary["analyses"] if a["kind"] == "unsafe"))
        assert [s.intervals[0][0] for s in region.slices] == pytest.approx([-(b**2) / 4 for b in BETAS])


def test_trace_continues_the_points_that_end_the_region(tmp_path):
    """With trace = true and no curve analyses named, the unsafe analysis itself continues the
    special points ending its interval on the source's diagram: the Hopf line mu = 0 and the fold
    curve mu = -beta^2/4 (closed forms), saved as branches of its own, and draws the outer boundary
    along the fold curve; the figure draws again from disk with them."""
    from flutter_casadi.studies.problem_file import load_problem_file
    from flutter_casadi.studies.replot import saved_results

    problem = load_problem_file(BAUTIN)
    unsafe = problem.analysis("unsafe")
    unsafe.options |= {"curves": [], "trace": True}
    result = run_problem(problem, tmp_path / "out")
    region = result.results["unsafe"]
    by_kind = {c.kind: c for c in region.curves}
    assert sorted(by_kind) == ["HB", "LPC"]
    beta = by_kind["LPC"].column("beta")
    assert by_kind["LPC"].column("mu") == pytest.approx(-(beta**2) / 4, abs=1e-8)
    assert np.max(np.abs(by_kind["HB"].column("mu"))) < 1e-9
    assert beta.min() < BETAS[0] and beta.max() > BETAS[-1]  # over the values' span and beyond
    x, b = region.outline.outer.T
    assert x == pytest.approx(-(b**2) / 4, abs=1e-9) and len(b) > 4 * len(BETAS)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    record = next(a for a in summary["analyses"] if a["id"] == "unsafe")
    ids = [b["id"] for b in summary["branches"]]
    assert len(set(ids)) == len(ids) and set(record["branches"]) == {c.id for c in region.curves}
    assert {b["analysis"] for b in summary["branches"] if b["id"] in record["branches"]} == {"unsafe"}
    again = saved_results(problem, tmp_path / "out", ["unsafe"])["unsafe"]
    assert [c.n_points for c in again.curves] == [c.n_points for c in region.curves]
    assert again.outline.outer == pytest.approx(region.outline.outer, abs=1e-15)
