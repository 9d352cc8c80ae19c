"""The convergence study's rates, and its sectioned smooth model against the plain one."""

import numpy as np
import pytest

from flutter_casadi.model.library.basic import basic_freeplay
from flutter_casadi.model.piecewise import deadband_model
from flutter_casadi.studies.deadband_convergence import observed_rates


def test_observed_rates_of_a_power_law():
    r = np.array([1e-2, 1e-3, 1e-4])
    assert observed_rates(r, 3 * r**2) == pytest.approx([2.0, 2.0])
    assert observed_rates(r, -5 * r) == pytest.approx([1.0, 1.0])


def test_sectioned_smooth_model_has_the_smooth_field_everywhere():
    smooth = basic_freeplay()
    sectioned = deadband_model("smooth-sectioned", lambda side: smooth, "theta", "delta")
    p = smooth.parameter_vector({"eps_ratio": 1e-3})
    for theta in (-0.003, 0.0, 0.001, 0.003):
        y = [theta, 1e-4, 0.01, -0.01]
        assert np.array_equal(sectioned.vector_field(sectioned.region_of(y, p), y, p), smooth(y, p))


def test_smooth_problems_are_the_figures_at_the_ratio_and_mesh_tolerance(tmp_path):
    from flutter_casadi.studies.deadband_convergence import smooth_problem
    from flutter_casadi.studies.problem_file import load_problem_file

    path = smooth_problem("fig12", 1e-5, tmp_path, 1e-8, "period_marks = [2.5]")
    problem = load_problem_file(path)
    assert problem.params["eps_ratio"] == 1e-5
    options = problem.analysis("equilibria").options
    assert options["mesh_tol"] == 1e-8 and options["period_marks"] == [2.5] and options["periodic"]


def test_mesh_tolerances_by_figure():
    from flutter_casadi.studies.deadband_convergence import MESH_TOL, mesh_tol_of, mesh_tolerances

    assert mesh_tolerances() == MESH_TOL == {"fig09": 1e-8, "fig12": 1e-7, "fig12@1e-05": 5e-9}
    assert [mesh_tol_of(MESH_TOL, "fig12", r) for r in (1e-4, 1e-5)] == [1e-7, 5e-9]
    assert mesh_tolerances(["1e-6", "fig12=1e-8"]) == {"fig09": 1e-6, "fig12": 1e-8}
    assert mesh_tolerances(["fig12=1e-6", "fig09@1e-4=1e-9"]) == {
        "fig09": 1e-8,
        "fig12": 1e-6,
        "fig09@0.0001": 1e-9,
    }
    with pytest.raises(ValueError, match="fig13"):
        mesh_tolerances(["fig13=1e-7"])


def test_a_finished_smooth_run_of_the_same_file_is_reused(tmp_path, monkeypatch):
    import json

    from flutter_casadi.studies import deadband_convergence as study

    path = study.smooth_problem("fig12", 1e-3, tmp_path, 1e-7)
    (tmp_path / path.stem).mkdir()
    summary = {"analyses": [{"id": "zero"}, {"id": "equilibria"}], "branches": []}
    (tmp_path / path.stem / "summary.json").write_text(json.dumps(summary))
    monkeypatch.setattr(study, "run_problem", lambda *args: pytest.fail("ran again"))
    assert study.smooth_run("fig12", 1e-3, tmp_path, 1e-7, reuse=True) == summary
    (tmp_path / path.stem / "summary.json").write_text(json.dumps({**summary, "interrupted": True}))
    assert study.finished_run(path) is None
    with pytest.raises(pytest.fail.Exception, match="ran again"):  # another tolerance: another file
        study.smooth_run("fig12", 1e-3, tmp_path, 1e-8, reuse=True)


# the smooth model's bowtie folds at e/d = 1e-5 and the homoclinic value there (the period-2.5 orbit of
# the families from the Hopf points), from the study (fig12 on meshes adapted to 5e-9, MESH_TOL)
SMOOTH_BOWTIE_FOLDS = (0.6182423322, 0.3271971820, 0.4099647713, 0.3830422937, 0.3841271698)
SMOOTH_HOMOCLINIC = 0.3661234983


@pytest.mark.slow
def test_the_true_deadband_bowtie_family_has_the_smooth_folds_and_homoclinic_value():
    """Figure 12 with the true deadband (about 75 s): the bowtie LCO's segmented family (four segments,
    crossing both corners) folds where the smooth one does at e/d = 1e-5, and runs into the homoclinic
    orbit at the smooth homoclinic value, each to 2e-9 (the study's differences there: 1e-10 to
    1.1e-9)."""
    from flutter_casadi.studies.deadband_convergence import deadband_bowtie

    bowtie = deadband_bowtie()
    assert bowtie["bowtie_signature"] == ["inside", "below", "inside", "above"]
    folds = [bowtie[f"bowtie_LPC{k + 1}"] for k in range(5)]
    assert folds == pytest.approx(SMOOTH_BOWTIE_FOLDS, abs=2e-9)
    assert bowtie["HOM"] == pytest.approx(SMOOTH_HOMOCLINIC, abs=2e-9) and bowtie["HOM_period"] > 4.0
