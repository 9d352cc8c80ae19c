"""The problem file's segmented analysis on the true-deadband model: its checks (one line each), its
run (the figure 9 flutter family ending at its grazings, the families past them, summary and arrays),
and the commands that take a smooth model only naming what to use instead."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support import PROBLEMS, assert_one_line_error, continuation_analysis

from flutter_casadi.errors import InputError
from flutter_casadi.model.library import load_model
from flutter_casadi.model.piecewise import PiecewiseModel
from flutter_casadi.studies.problem_file import load_problem_file

HB1, HB2 = 0.0922022521, 0.2761061302  # the linear model's Hopf points at K_psi = 0.3 (spec)
LPC = 0.2804980083  # the true deadband's fold of cycles (tests/periodic/test_segmented.py)
DEADBAND = "model = 'basic-deadband'\n[params]\nK_psi = 0.3\n"
START = "start = { state = [0.002, 0.0004, 0.0, 0.0], t_end = 20.0 }\n"


def segmented(*keys: str, start: str = START) -> str:
    lines = [
        "[[analysis]]",
        "id = 'flutter'",
        "kind = 'segmented'",
        "param = 'K_theta'",
        "range = [0.0, 0.5]",
    ]
    return "\n".join([*lines, "params = { K_theta = 0.15 }", *keys]) + "\n" + start


def test_the_deadband_models_are_built_in():
    for name in ("basic-deadband", "gimballed-deadband"):
        model = load_model(name)
        assert isinstance(model, PiecewiseModel) and model.name == name
        assert [r.name for r in model.regions] == ["below", "inside", "above"]
        assert model.check_param("delta") == list(model.params).index("delta")


BAD = [
    (
        DEADBAND + continuation_analysis("a", "K_theta", (0, 1)),
        "(a).kind: 'continuation' takes a smooth model",
    ),
    ("model = 'basic-freeplay'\n" + segmented(), "'segmented' takes a piecewise-smooth model"),
    (DEADBAND + segmented().replace("range = [0.0, 0.5]", "range = [0.2, 0.5]"), "outside [0.2, 0.5]"),
    (DEADBAND + segmented(start="start = [0.002, 0.0004, 0.0, 0.0]\n"), "(flutter).start: expected {state"),
    (DEADBAND + segmented(start="start = { state = [0.002, 0.0004], t_end = 20.0 }\n"), "needs 4 values"),
    (DEADBAND + segmented("intervals = 1"), "(flutter).intervals: expected an integer >= 2"),
    (DEADBAND + segmented("settings = { step = 1 }"), "settings.step: unknown setting"),
]


@pytest.mark.parametrize(("text", "fragment"), BAD)
def test_bad_segmented_analyses_are_one_line(cli, tmp_path, text, fragment):
    path = tmp_path / "problem.toml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_problem_file(path)
    assert fragment in str(info.value)
    assert_one_line_error(cli("run", path, "-o", tmp_path / "out"), fragment)


@pytest.mark.parametrize(
    "argv",
    [
        ["continue", "basic-deadband", "--param", "K_theta", "--range", "0", "1"],
        ["linear", "basic-deadband"],
        ["map", "basic-deadband", "--x", "K_theta", "0", "1", "--y", "K_psi", "0", "1"],
        ["codegen", "gimballed-deadband", "-o", "out"],
    ],
)
def test_smooth_only_commands_name_what_to_use_instead(cli, argv):
    twin = argv[1].replace("deadband", "freeplay")
    assert_one_line_error(cli(*argv), "piecewise-smooth", 'kind = "segmented"', twin)


def test_models_lists_the_regions_of_a_deadband_model(cli):
    run = cli("models", "basic-deadband")
    assert run.code == 0 and "regions: below, inside, above" in run.out and "upper theta = +delta" in run.out


def test_segmented_run_writes_the_flutter_family_and_the_families_past_its_grazings(cli, tmp_path):
    path = tmp_path / "problem.toml"
    path.write_text(DEADBAND + segmented("intervals = 10", "settings = { ds = 0.005, ds_max = 0.02 }"))
    out = tmp_path / "out"
    run = cli("run", path, "-o", out)
    assert run.code == 0, run.err
    summary = json.loads((out / "summary.json").read_text())
    flutter, *past = summary["branches"]
    assert [b["kind"] for b in summary["branches"]] == ["periodic"] * 3
    assert flutter["notes"] == ["signature inside -upper-> above -upper->"]
    assert [s["reason"] for s in flutter["stop_reason"]] == ["special_point", "special_point"]
    grazings = sorted(s["params"]["K_theta"] for s in flutter["special_points"] if s["type"] == "GR")
    assert grazings == pytest.approx([HB1, HB2], abs=1e-9)
    (fold,) = [s for s in flutter["special_points"] if s["type"] == "LPC"]
    assert fold["params"]["K_theta"] == pytest.approx(LPC, abs=1e-7) and fold["located"]
    assert len(fold["multipliers"]) == 4 and fold["period"] > 0
    for branch, hopf in zip(past, (HB1, HB2), strict=True):  # the linear centre at each Hopf value
        assert branch["notes"] == ["signature above -no crossing->"] and branch["parent"][0] == 0
        assert sorted(s["reason"] for s in branch["stop_reason"]) == ["collapsed", "special_point"]
        with np.load(out / branch["arrays"]) as arrays:
            assert np.allclose(arrays["K_theta"], hopf, atol=1e-9)  # a vertical family
    with np.load(out / flutter["arrays"]) as arrays:
        delta = load_model("basic-deadband").params["delta"]  # every orbit crosses the corner theta = d
        assert (arrays["min_theta"] <= delta + 1e-12).all() and (arrays["max_theta"] > delta).all()
        assert arrays["min_theta"][[0, -1]] == pytest.approx(delta, rel=1e-9)  # the grazings
        assert arrays["stable"].size == flutter["n_points"] and arrays["period"].min() > 0
    assert (
        summary["plots"] == ["problem.png"]
        and "segmented (hybrid) periodic orbits" in (out / "summary.md").read_text()
    )


def test_the_deadband_figure_9_problem_file_reads():
    problem = load_problem_file(PROBLEMS / "deadband_fig09.toml")
    (analysis,) = problem.analyses
    assert analysis.kind == "segmented" and analysis.options["switch"] and len(analysis.options["start"]) == 2
    assert problem.panels[0]["deadband"] == pytest.approx(np.deg2rad(0.1))
