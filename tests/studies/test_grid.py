"""Parameter studies: one answer on every executor, Hopf points against linear crossings, restarts
that redo only what is missing, failures recorded without stopping the others, and the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support import assert_one_line_error, bautin_folds_problem, continuation_problem

from flutter_casadi import linear, load_model
from flutter_casadi.errors import InputError
from flutter_casadi.studies import grid as studies
from flutter_casadi.studies import io
from flutter_casadi.studies.grid import StudyResults, load_study, run_study_jobs

K_PSI = [0.2, 0.3, 0.5]  # one, two and no Hopf points on the trivial branch in K_theta over [0, 0.5]

PROBLEM = 'title = "basic: equilibria in K_theta"\n' + continuation_problem(
    "basic", "eq", "K_theta", (0.0, 0.5), "switch = false"
)

SHIFTED = '''
from flutter_casadi import Model

def shifted():
    """x' = mu + c - x^2: no equilibrium at all for mu + c < 0."""
    return Model(name="shifted", states=["x"], params={"mu": 1.0, "c": 0.0},
                 rhs=lambda y, p: [p["mu"] + p["c"] - y[0] ** 2])
'''


@pytest.fixture(scope="module")
def problem(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("problem") / "basic_hb.toml"
    path.write_text(PROBLEM)
    return path


@pytest.fixture(scope="module")
def serial(problem, tmp_path_factory) -> StudyResults:
    study = load_study(problem, {"K_psi": K_PSI}, tmp_path_factory.mktemp("serial"))
    return study.run(executor="serial")


def points(results: StudyResults) -> dict[float, list[tuple[str, np.ndarray]]]:
    """Per K_psi, every special point as (type, [K_theta, omega, *state])."""
    return {
        job.params["K_psi"]: [
            (sp["type"], np.array([sp["params"]["K_theta"], sp.get("omega", 0.0), *sp["state"]]))
            for sp in results.special_points(job)
        ]
        for job in results.jobs
    }


def assert_same_points(a: StudyResults, b: StudyResults) -> None:
    pa, pb = points(a), points(b)
    assert pa.keys() == pb.keys()
    for k in pa:
        assert [t for t, _ in pa[k]] == [t for t, _ in pb[k]], k
        for (_, x), (_, y) in zip(pa[k], pb[k], strict=True):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)


def test_serial_study_finds_the_hopf_points(serial):
    assert [len(serial.special_points(j, "HB")) for j in serial.jobs] == [1, 2, 0]
    assert all(r["status"] == "ok" for r in serial.records.values())
    summary = json.loads((serial.out_dir / "summary.json").read_text())
    assert [j["params"] for j in summary["jobs"]] == [{"K_psi": v} for v in K_PSI]
    assert [b["id"] for b in summary["branches"]] == [0, 1, 2]
    assert [b.n_points for b in io.load_branches(serial.out_dir)] == [
        b["n_points"] for b in summary["branches"]
    ]


def test_process_pool_gives_the_same_points(serial, problem, tmp_path):
    results = load_study(problem, {"K_psi": K_PSI}, tmp_path).run(executor="process", workers=2)
    assert sorted(results.computed) == sorted(j.key for j in serial.jobs)
    assert_same_points(serial, results)


def test_dask_local_cluster_gives_the_same_points(serial, problem, tmp_path):
    distributed = pytest.importorskip("distributed")
    study = load_study(problem, {"K_psi": K_PSI}, tmp_path)
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        results = run_study_jobs(study.jobs, study.out_dir, scheduler=cluster.scheduler_address)
    assert len(results.computed) == len(K_PSI)
    assert_same_points(serial, results)


def test_hopf_points_agree_with_linear_eigenvalue_crossings(serial):
    model = load_model("basic")
    for job in serial.jobs:
        sweep = linear.sweep(model, "K_theta", np.linspace(0.0, 0.5, 201), dict(job.params))
        crossings = [c for c in sweep.crossings() if c.type == "hopf"]
        found = serial.special_points(job, "HB")
        assert len(found) == len(crossings), job.label
        for sp, c in zip(found, crossings, strict=True):
            assert abs(sp["params"]["K_theta"] - c.value) < 1e-8
            assert abs(sp["omega"] - c.omega) < 1e-8 * c.omega


def test_restart_runs_only_the_missing_jobs(problem, tmp_path, monkeypatch):
    study = load_study(problem, {"K_psi": [0.2, 0.3, 0.4, 0.5]}, tmp_path)
    keys = [j.key for j in study.jobs]
    real, calls = studies.execute, []

    def interrupted_after_two(job):
        if len(calls) == 2:
            raise KeyboardInterrupt  # Ctrl-C during the third job
        calls.append(job.key)
        return real(job)

    monkeypatch.setattr(studies, "execute", interrupted_after_two)
    with pytest.raises(KeyboardInterrupt):
        study.run(executor="serial")
    status = [j["status"] for j in json.loads((tmp_path / "study.json").read_text())["jobs"]]
    assert status == ["ok", "ok", "pending", "pending"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [j["status"] for j in summary["jobs"]] == status and summary["interrupted"] is True
    first = {k: (tmp_path / "jobs" / k / "summary.json").stat().st_mtime_ns for k in keys[:2]}

    calls.clear()
    monkeypatch.setattr(studies, "execute", lambda job: calls.append(job.key) or real(job))
    results = study.run(executor="serial")
    assert calls == results.computed == keys[2:]
    assert first == {k: (tmp_path / "jobs" / k / "summary.json").stat().st_mtime_ns for k in keys[:2]}

    monkeypatch.undo()
    (tmp_path / "jobs" / keys[1] / "summary.json").unlink()  # one result lost
    again = study.run(executor="process", workers=2)
    assert again.computed == [keys[1]]
    assert_same_points(results, again)


def test_a_failing_job_is_recorded_and_the_others_complete(tmp_path):
    (tmp_path / "shifted.py").write_text(SHIFTED)
    (tmp_path / "shifted.toml").write_text(
        continuation_problem("shifted.py:shifted", "eq", "mu", (0.5, 2.0), "start = [1.0]")
    )
    study = load_study(tmp_path / "shifted.toml", {"c": [0.0, -5.0, 0.5]}, tmp_path / "out")
    results = study.run(executor="process", workers=2)
    status = {j.params["c"]: results.records[j.key] for j in study.jobs}
    assert status[0.0]["status"] == status[0.5]["status"] == "ok"
    assert status[-5.0]["status"] == "failed" and "\n" not in status[-5.0]["reason"]
    assert status[-5.0]["reason"]
    assert results.failed == [study.jobs[1]]
    # the fold x = 0 of each good job, at mu = -c, is outside the range: end points only
    assert all(sp["type"] == "EP" for j in (study.jobs[0], study.jobs[2]) for sp in results.special_points(j))
    rerun = study.run(executor="serial")
    assert rerun.computed == []  # a failure is a result
    assert study.run(executor="serial", retry_failed=True).computed == [study.jobs[1].key]


def test_cli_study_runs_and_resumes(cli, problem, tmp_path):
    run = cli("study", problem, "--over", "K_psi=0.2,0.3", "--executor", "serial", "-o", tmp_path)
    assert run.code == 0, run.err
    assert "HB" in run.out and "2 run now" in run.out
    summary = run.summary(tmp_path)
    assert [j["status"] for j in summary["jobs"]] == ["ok", "ok"]
    assert sum(sp["type"] == "HB" for b in summary["branches"] for sp in b["special_points"]) == 3
    again = cli("study", problem, "--over", "K_psi=0.2:0.3:2", "--executor", "serial", "-o", tmp_path)
    assert again.code == 0 and "0 run now, 2 from disk" in again.out
    assert "--over" in cli("study", "--help").out


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--over", "K_pssi=0.1,0.2"], "K_pssi"),
        (["--over", "K_psi=0.1,x"], "malformed --over"),
        (["--over", "K_psi"], "malformed --over"),
        (["--over", "K_psi=0.1", "--over", "K_psi=0.2"], "twice"),
        (["--over", "K_theta=0.1,0.2"], "continued"),
        (["--over", "K_psi=0.2", "--workers", "0"], "--workers"),
        (["--over", "K_psi=0.2", "--scheduler", "localhost"], "malformed --scheduler"),
        (["--over", "K_psi=0.2", "--scheduler", "tcp://127.0.0.1:9"], "cannot reach the Dask scheduler"),
    ],
)
def test_cli_bad_input_is_one_line(cli, problem, tmp_path, argv, fragment):
    assert_one_line_error(cli("study", problem, *argv, "-o", tmp_path), fragment)


BAUTIN_FOLDS = bautin_folds_problem((-0.12, 0.02), (0.35, 0.65), "ntst = 10", "params = { mu = -0.1 }")


def test_study_folds_of_cycles_lie_on_the_continued_lpc_curve(tmp_path):
    """Figure 14's cross-check on the Bautin normal form: the LPC of each study member (one beta, its
    cycle family in mu) lies on the LPC curve continued in (mu, beta) from beta = 0.5, and both on the
    closed form mu = -beta^2 / 4."""
    from flutter_casadi.studies.run import run_problem

    path = tmp_path / "bautin.toml"
    path.write_text(BAUTIN_FOLDS)
    (curve,) = run_problem(path, tmp_path / "run").results["folds"]
    mu, beta = curve.column("mu"), curve.column("beta")
    np.testing.assert_allclose(mu, -(beta**2) / 4, atol=1e-8)
    study = load_study(path, {"beta": [0.4, 0.6]}, tmp_path / "study", analyses=["eq"])
    assert [a.id for a in study.jobs[0].analyses] == ["eq"]
    results = study.run(executor="serial")
    order = np.argsort(beta)
    for job in results.jobs:
        (fold,) = results.special_points(job, "LPC")
        b = fold["params"]["beta"]
        assert b == job.params["beta"] and fold["located"]
        assert abs(fold["params"]["mu"] - np.interp(b, beta[order], mu[order])) < 1e-5  # the polyline
        assert abs(fold["params"]["mu"] + b**2 / 4) < 1e-8


@pytest.mark.parametrize(
    ("ids", "fragment"), [(["nope"], "--analysis nope: no continuation"), (["folds"], "source 'eq' must")]
)
def test_picking_analyses_is_checked(tmp_path, ids, fragment):
    path = tmp_path / "bautin.toml"
    path.write_text(BAUTIN_FOLDS)
    with pytest.raises(InputError, match=fragment):
        load_study(path, {"beta": [0.4]}, tmp_path / "study", analyses=ids)
