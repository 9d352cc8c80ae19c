"""End-to-end reproductions of the paper's figures from their problem files, at reduced resolution
where a figure is costly; the full resolutions are marked slow."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support import PROBLEMS

from flutter_casadi.studies.problem_file import load_problem_file
from flutter_casadi.studies.run import run_problem


def run(name: str, tmp_path: Path, *replace: tuple[str, str] | None) -> dict:
    """Run ``problems/NAME.toml`` into tmp_path, with lines of it replaced (a coarser mesh, say)."""
    text = (PROBLEMS / f"{name}.toml").read_text()
    for old_new in filter(None, replace):
        assert old_new[0] in text
        text = text.replace(*old_new)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    run_problem(path, tmp_path / "out")
    return json.loads((tmp_path / "out" / "summary.json").read_text())


def specials(summary: dict, kind: str, branch_kind: str | None = None) -> list[dict]:
    return [
        s
        for b in summary["branches"]
        if branch_kind is None or b["kind"] == branch_kind
        for s in b["special_points"]
        if s["type"] == kind
    ]


def test_fig08_linear_basic_model(tmp_path):
    summary = run("fig08", tmp_path)
    (bp,) = specials(summary, "BP")[:1]
    hb = sorted(s["params"]["K_theta"] for s in specials(summary, "HB"))
    assert bp["params"]["K_theta"] == pytest.approx(0.0359815444, abs=1e-9)
    assert hb == pytest.approx([0.0922022521, 0.2761061302], abs=1e-9)
    crossings = summary["analyses"][0]["crossings"]
    assert sorted(round(c["value"], 9) for c in crossings) == [0.035981544, 0.092202252, 0.27610613]
    assert (tmp_path / "out" / "fig08.png").stat().st_size > 20_000


def test_fig07a_boundary_and_hopf_bulge(tmp_path):
    summary = run("fig07a", tmp_path)
    bt = specials(summary, "BT")
    assert len(bt) == 2
    a, b = (s["params"] for s in bt)
    assert a["K_theta"] == pytest.approx(b["K_psi"], abs=1e-9) and a["K_psi"] == pytest.approx(
        b["K_theta"], abs=1e-9
    )
    kinds = {c["type"] for c in summary["analyses"][0]["boundaries"]}
    assert kinds == {"hopf", "divergence"}


def test_fig10_hopf_points_against_sharpness(tmp_path):
    summary = run("fig10", tmp_path)
    uz = {
        (round(s["params"]["eps_ratio"], 12), s["params"]["K_theta"] > 0.2): s
        for s in specials(summary, "UZ")
    }
    for upper in (False, True):
        low, mid = uz[(1e-5, upper)]["params"]["K_theta"], uz[(1e-4, upper)]["params"]["K_theta"]
        assert abs(mid - low) < 1e-9  # no perceptible change below e/d = 1e-4
    assert uz[(1e-2, True)]["params"]["K_theta"] - uz[(1e-4, True)]["params"]["K_theta"] > 1e-5


def test_fig09_at_reduced_mesh(tmp_path):
    """The flutter LCO family on meshes adapted to 1e-4 (not the default 1e-6): its fold of cycles within
    2e-5 of the reference's 0.2804980."""
    summary = run("fig09", tmp_path, ("periodic = true\n", "periodic = true\nmesh_tol = 1e-4\n"))
    lpc = specials(summary, "LPC", "periodic")
    assert len(lpc) == 2
    for s in lpc:
        assert s["params"]["K_theta"] == pytest.approx(0.2804980401, abs=2e-5)
    hb = sorted({round(s["params"]["K_theta"], 10) for s in specials(summary, "HB", "equilibrium")})
    assert hb == [0.0922022521, 0.2761061302]
    (uz,) = [s for s in specials(summary, "UZ", "periodic") if s["max"][0] > 0]
    assert uz["period"] == pytest.approx(0.3561623551, rel=2e-4) and uz["stable"]
    assert np.rad2deg(uz["max"][0]) == pytest.approx(0.175694146, rel=2e-3)


@pytest.mark.parametrize("name", ["fig04", "fig05", "fig06", "fig07b"])
def test_quick_figures_run(tmp_path, name):
    summary = run(name, tmp_path)
    assert summary["plots"] == [f"{name}.png"]
    assert (tmp_path / "out" / f"{name}.png").stat().st_size > 20_000


@pytest.mark.slow
def test_fig09_full_resolution(tmp_path):
    summary = run("fig09", tmp_path)
    for s in specials(summary, "LPC", "periodic"):
        assert s["params"]["K_theta"] == pytest.approx(0.2804980401, abs=1e-7)
    for s in specials(summary, "UZ", "periodic"):
        assert s["period"] == pytest.approx(0.3561623551, rel=2e-6)


def test_fig19_hb0_curves_are_the_linear_boundary_over_the_deadband_slope(tmp_path):
    """On the zero branch the freeplay model is the linear one with K_p scaled by
    sigma(e/d) = (2/pi)(atan r - r/(1 + r^2)): each HB0 curve times sigma is the linear Hopf boundary,
    K_p = 0.39745 at K_q2 = 0.4 (omega 0.42146/rev) and 0.40543 at K_q2 = 1.0 (gimballed-model.md).
    And the unsafe regions at K_q2 = 0.4 (the diagrams' families a few steps each) lie above the main
    branch's Hopf point, the linear boundary."""
    reduced = ("n = [100, 70]", "n = [5, 5]"), ("max_steps = 150", "max_steps = 8")
    summary = run("fig19", tmp_path, *reduced, ("values = [0.3, 0.4, 0.7, 1.2]", "values = [0.4]"))
    for a in (a for a in summary["analyses"] if a["kind"] == "unsafe"):  # the diagrams' own K_q2
        (s,) = a["slices"]  # a stable bowtie beside the main branch, stable above its Hopf point
        assert s["linear"] == pytest.approx(0.3975, abs=2e-4) and s["intervals"]
        assert all(s["linear"] < lo < hi for lo, hi in s["intervals"])
    curves = [b for b in summary["branches"] if b["kind"] == "HB"]
    assert len(curves) == 3
    for b in curves:
        a = np.load(tmp_path / "out" / b["arrays"])
        r = b["special_points"][0]["params"]["eps_ratio"]
        sigma = (2 / np.pi) * (np.arctan(r) - r / (1 + r * r))
        order = np.argsort(a["K_q2"])
        at = np.interp([0.4, 1.0], a["K_q2"][order], a["K_p"][order] * sigma)
        assert at == pytest.approx([0.39745, 0.40543], rel=2e-4)
    assert sorted(round(b["special_points"][0]["params"]["eps_ratio"], 6) for b in curves) == [
        0.008,
        0.009,
        0.01,
    ]


@pytest.mark.slow
def test_fig14_unsafe_region_curves(tmp_path):
    """Figure 14 with short two-parameter curves and the unsafe region at K_psi = 0.2 alone (the
    source's own diagram): each curve through K_psi = 0.2 passes the point it started from there (the
    linear Hopf value 0.3182342685, the folds F1' and F2', the homoclinic orbit); the region there
    runs from the bowtie's first stable fold beside the Hopf point to F1'."""
    values = "values = [0.17, 0.175, 0.18, 0.185, 0.19, 0.195, 0.2, 0.205, 0.21, 0.215, 0.22]"
    short = [(f"max_steps = {n},", "max_steps = 15,") for n in (200, 600, 2500)]
    summary = run("fig14", tmp_path, *short, (values, "values = [0.2]"))
    (unsafe,) = [a for a in summary["analyses"] if a["kind"] == "unsafe"]
    (s,) = unsafe["slices"]
    assert s["linear"] == pytest.approx(0.3182342685, abs=1e-7) and s["outer"] == pytest.approx(
        0.6183, abs=2e-4
    )
    assert s["linear"] - 1e-9 <= s["intervals"][0][0] < 0.33 and s["intervals"][-1][1] == s["outer"]
    by_kind = {}
    for b in summary["branches"]:
        by_kind.setdefault(b["kind"], []).append(np.load(tmp_path / "out" / b["arrays"]))

    def at_0_2(a):
        order = np.argsort(a["K_psi"])
        return float(np.interp(0.2, a["K_psi"][order], a["K_theta"][order]))

    assert [at_0_2(a) for a in by_kind["HB"]] == pytest.approx([0.3182342685], abs=1e-7)
    folds = sorted(at_0_2(a) for a in by_kind["LPC"] if a["K_psi"].min() <= 0.2 <= a["K_psi"].max())
    assert {round(f, 3) for f in folds} == {0.41, 0.618}  # F2' and F1'
    assert (folds[0], folds[-1]) == pytest.approx((0.4100, 0.6183), abs=2e-4)
    assert all(abs(at_0_2(a) - 0.3661) < 5e-4 for a in by_kind["HOM"])


# Each problem file runs somewhere: in a test of its own above (or in test_fig17_fig18.py), or below.
OWN_TESTS = {
    *("fig04", "fig05", "fig06", "fig07a", "fig07b", "fig08", "fig09", "fig10", "fig14", "fig18", "fig19"),
}
REST = {  # name: a line replaced (fig15: NTST 30, not 80, ten minutes: its full run takes an hour)
    "deadband_fig09": None,
    "fig11": None,
    "fig12": None,
    "fig13": None,
    "fig15": ("ntst = 80", "ntst = 30"),
    "fig16": None,
    "fig17": None,
    "unsafe_sharpness": ("values = [0.17, 0.19, 0.21, 0.25]", "values = [0.19, 0.21]"),
    "unsafe_sharpness_gimballed": ("values = [0.4, 1.0]", "values = [0.4]"),
}
QUICK_REST = {"fig16"}  # seconds; the others take minutes


def test_every_problem_file_is_run_by_a_test():
    assert {p.stem for p in PROBLEMS.glob("*.toml")} == OWN_TESTS | set(REST)


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=[] if n in QUICK_REST else [pytest.mark.slow]) for n in REST]
)
def test_the_other_problem_files_run(tmp_path, name):
    """Every analysis recorded with its arrays, file or branches, every branch with points, the figure."""
    summary = run(name, tmp_path, REST[name])
    out = tmp_path / "out"
    problem = load_problem_file(PROBLEMS / f"{name}.toml")
    assert [a["id"] for a in summary["analyses"]] == [a.id for a in problem.analyses]
    for record in summary["analyses"]:
        written = record.get("arrays") or record.get("file")  # a classification's records: a JSON file
        assert (out / written).is_file() if written else record["branches"], record["id"]
    assert summary["branches"] and all(b["n_points"] >= 2 for b in summary["branches"])
    assert "interrupted" not in summary and summary["plots"] == [f"{name}.png"]
    assert (out / f"{name}.png").stat().st_size > 20_000
