"""flutter-track plot: a problem's figure and summary.md drawn again from its results directory,
the results rebuilt as they were computed (the unsafe region's outline along its curves included), and the
analyses that cannot be redrawn refused in one line."""

from __future__ import annotations

import numpy as np
import pytest
from support import DATA, assert_one_line_error

from flutter_casadi.errors import InputError
from flutter_casadi.studies.problem_file import load_problem_file
from flutter_casadi.studies.replot import replot, saved_results
from flutter_casadi.studies.run import run_problem

BAUTIN = DATA / "bautin_unsafe.toml"


def test_replot_rebuilds_what_the_run_computed(cli, tmp_path):
    out = tmp_path / "out"
    run = run_problem(BAUTIN, out)
    problem = load_problem_file(BAUTIN)
    saved = saved_results(problem, out, ["diagram", "folds", "unsafe"])
    for name in ("diagram", "folds"):
        for before, after in zip(run.results[name], saved[name], strict=True):
            for a, b in zip(before.points, after.points, strict=True):
                assert {k: b.values[k] for k in a.values} == pytest.approx(a.values, nan_ok=True)
                assert a.stable == b.stable
            assert [(s.type, s.index) for s in before.special] == [(s.type, s.index) for s in after.special]
    region = saved["unsafe"]
    assert region.outline.outer == pytest.approx(run.results["unsafe"].outline.outer, abs=1e-15)
    assert [s.intervals for s in region.slices] == [s.intervals for s in run.results["unsafe"].slices]
    figure, summary = out / "bautin_unsafe.png", out / "summary.md"
    written = summary.read_text()
    assert "- outer boundary, beta from" in written
    figure.unlink()
    summary.unlink()
    problem.panels[0]["xlim"] = [-0.25, 0.05]  # a panel changed: drawn without recomputing
    assert replot(problem, out) == figure and figure.stat().st_size > 10_000
    assert summary.read_text() == written  # the summary written again from the same results
    figure.unlink()
    done = cli("plot", BAUTIN, "-o", out)
    assert done.code == 0 and figure.is_file() and str(figure) in done.out


def test_replot_refuses_what_is_not_on_disk(cli, tmp_path):
    assert_one_line_error(cli("plot", BAUTIN, "-o", tmp_path / "none"), "no summary.json")
    out = tmp_path / "out"
    problem = tmp_path / "sim.toml"
    problem.write_text(
        'model = "basic"\n[[analysis]]\nid = "s"\nkind = "simulate"\nstart = [0.01, 0, 0, 0]\nt_end = 1.0\n'
    )
    assert cli("run", problem, "-o", out).code == 0
    assert_one_line_error(cli("plot", problem, "-o", out), "analysis 's'", "not kept whole")
    assert_one_line_error(cli("plot", BAUTIN, "-o", out), "no saved result of analysis 'unsafe'")
    assert np.load(out / "simulate_s.npz")["t"].size > 0  # the run's own results untouched
    problem = load_problem_file(BAUTIN)
    problem.panels[0]["plot"] = "orbits"
    with pytest.raises(InputError, match=r"panel\[0\] \(orbits\) draws orbit profiles"):
        replot(problem, out)
