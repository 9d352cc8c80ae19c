"""ProblemFile files: strict checking with one-line errors, and `run` writing data, figure and summary.md."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest
from support import (
    MODELS,
    assert_one_line_error,
    bautin_folds_problem,
    continuation_analysis,
    continuation_problem,
    user_model,
)

from flutter_casadi.errors import InputError
from flutter_casadi.studies import io
from flutter_casadi.studies.problem_file import load_problem_file

FOLD = user_model("fold")
HOPF = user_model("hopf")

STUDY = f"""
title = "fold and Hopf normal forms"
model = "{MODELS / "normal_forms.py"}:hopf"

[params]
w = 3.0

[[analysis]]
id = "profile"
kind = "profile"

[[analysis]]
id = "modes"
kind = "modes"

[[analysis]]
id = "sweep"
kind = "sweep"
param = "mu"
range = [-1.0, 1.0]
n = 21

[[analysis]]
id = "map"
kind = "map"
x = "mu"
x_range = [-1.0, 1.0]
y = "w"
y_range = [1.0, 4.0]
n = [9, 7]

[[analysis]]
id = "eq"
kind = "continuation"
param = "mu"
range = [-1.0, 1.0]
marks = [0.5]
[analysis.params]
mu = -0.5
[analysis.settings]
max_steps = 500

[figure]
columns = 3

[[panel]]
analysis = "profile"

[[panel]]
analysis = "eq"
plot = "bifurcation"
y = "x"
scale = "deg"
deadband = 0.01

[[panel]]
analysis = "sweep"
plot = "frequency-damping"

[[panel]]
analysis = "sweep"
plot = "root-locus"

[[panel]]
analysis = "map"

[[panel]]
analysis = "modes"
mode = 1
"""


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_run_writes_everything(cli, tmp_path):
    problem = write(tmp_path, STUDY)
    out = tmp_path / "out"
    run = cli("run", problem, "-o", out)
    assert run.code == 0, run.err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"] == "hopf" and summary["params"]["w"] == 3.0 and summary["plots"] == ["study.png"]
    assert [a["id"] for a in summary["analyses"]] == ["profile", "modes", "sweep", "map", "eq"]
    for record in summary["analyses"]:
        assert "arrays" not in record or (out / record["arrays"]).is_file()
    sweep = summary["analyses"][2]
    (crossing,) = sweep["crossings"]
    assert crossing["type"] == "hopf" and crossing["value"] == pytest.approx(0.0, abs=1e-10)
    assert crossing["omega"] == pytest.approx(3.0)
    (hb,) = [s for b in summary["branches"] for s in b["special_points"] if s["type"] == "HB"]
    assert abs(hb["params"]["mu"]) < 1e-9 and hb["omega"] == pytest.approx(3.0, abs=1e-9)
    assert all(b["analysis"] == "eq" for b in summary["branches"])
    assert (out / "study.png").stat().st_size > 10_000
    markdown = (out / "summary.md").read_text()
    assert "| HB |" in markdown and "fold and Hopf normal forms" in markdown
    assert "eigenvalue crossings in mu" in markdown and "| hopf | 0 | 3 | x |" in markdown
    _, arrays = io.read_results(out)
    assert set(arrays) == {b["id"] for b in summary["branches"]}


def test_run_defaults_to_results_name(cli, tmp_path, monkeypatch):
    problem = write(tmp_path, f'model = "{FOLD}"\n[[analysis]]\nid = "p"\nkind = "profile"\n', "fig99.toml")
    monkeypatch.chdir(tmp_path)
    assert cli("run", problem).code == 0
    assert (tmp_path / "results" / "fig99" / "fig99.png").is_file()


def test_degrees_and_user_model_beside_the_file(tmp_path):
    (tmp_path / "m.py").write_text(
        "from flutter_casadi import Model\n"
        "def build():\n"
        "    return Model('m', ['x'], {'mu': 0.0, 'delta': 0.0}, lambda y, p: [p['mu'] - y[0]])\n"
    )
    head = 'model = "m.py:build"\n[params]\ndelta_deg = 0.1\n'
    panel = ["[[panel]]", 'analysis = "eq"', "deadband = true"]
    eq = continuation_analysis("eq", "mu", (-1, 1), "start = [[0.0], [0.5]]", *panel)
    problem = load_problem_file(write(tmp_path, head + eq))
    assert problem.params == {"delta": pytest.approx(np.deg2rad(0.1))}
    assert problem.analyses[0].options["start"] == [[0.0], [0.5]]
    assert problem.panels[0]["plot"] == "bifurcation" and problem.panels[0]["deadband"] == pytest.approx(
        np.deg2rad(0.1)
    )


HEAD = "model = 'basic'\n"
MODES = "[[analysis]]\nid = 'a'\nkind = 'modes'\n"
SWEEP = "[[analysis]]\nid = 'a'\nkind = 'sweep'\nparam = 'K_theta'\n"
CONTINUATION = continuation_analysis("a", "K_theta", (0, 1))
CURVE = "[[analysis]]\nid = 'c'\nkind = 'curve'\nsource = 'a'\nsecond = 'K_psi'\nsecond_range = [0, 1]\n"
MAP = "[[analysis]]\nid = 'm'\nkind = 'map'\nx = 'K_theta'\nx_range = [0, 1]\ny = 'K_psi'\ny_range = [0, 1]\n"
CYCLES = continuation_analysis("a", "K_theta", (0, 1), "periodic = true")
UNSAFE = "[[analysis]]\nid = 'u'\nkind = 'unsafe'\nsource = 'a'\nsecond = 'K_psi'\nvalues = [0.2]\n"
BAD = [
    (HEAD + "[[analysis]\n", "malformed TOML"),
    (HEAD + "colour = 1\n" + MODES, "top level.colour: unknown key"),
    ("model = 'nosuch'\n" + MODES, "unknown model 'nosuch'"),
    (HEAD + "[params]\nK_x = 1\n" + MODES, "params.K_x"),
    (HEAD + "[params]\nK_psi = 'soft'\n" + MODES, "expected a number"),
    (HEAD + "[params]\ndelta_deg = 0.1\n" + MODES, "delta_deg"),
    (HEAD, "missing key 'analysis'"),
    (HEAD + "[[analysis]]\nid = 'a'\nkind = 'fourier'\n", "analysis[0].kind: expected one of"),
    (HEAD + SWEEP, "missing key 'range'"),
    (HEAD + SWEEP + "range = [1, 0]\n", "LO < HI"),
    (HEAD + SWEEP + "range = [0, 1]\nn = 1.5\n", ".n: expected an integer"),
    (HEAD + SWEEP.replace("K_theta", "K_q") + "range = [0, 1]\n", "(a).param"),
    (HEAD + MODES + "rnage = 1\n", "(a).rnage: unknown key"),
    (HEAD + MODES + "state = [0, 0]\n", "needs 4 values"),
    (HEAD + MODES + MODES, "unique"),
    (HEAD + CONTINUATION + "[analysis.settings]\nstep = 1\n", "settings.step: unknown setting"),
    (HEAD + CONTINUATION + "[analysis.settings]\nmax_steps = 'many'\n", "settings.max_steps: expected int"),
    (HEAD + MODES + "[[panel]]\nanalysis = 'b'\n", "no analysis 'b'"),
    (HEAD + MODES + "[[panel]]\nanalysis = 'a'\nplot = 'map'\n", "draws map"),
    (HEAD + MODES + "[[panel]]\nanalysis = 'a'\nscale = 'rad'\n", '"deg"'),
    (HEAD + CONTINUATION + "[[panel]]\nanalysis = 'a'\ndeadband = true\n", "no parameter 'delta'"),
    (HEAD + CONTINUATION + CURVE + "points = ['UZ']\n", "(c).points: expected types among HB, LP"),
    (HEAD + CONTINUATION + CURVE + "within = [0.5]\n", "(c).within: expected [LO, HI]"),
    (HEAD + CONTINUATION + CURVE + "adapt_every = -1\n", "(c).adapt_every: expected an integer >= 0"),
    (HEAD + MAP + "model = 'nosuch'\n", "(m).model: unknown model 'nosuch'"),
    (HEAD + CYCLES + UNSAFE + "curves = ['c']\n" + CURVE, "'u'.curves: 'c' is no earlier curve analysis in"),
    (HEAD + CYCLES + CURVE.replace("K_psi", "C_psi") + UNSAFE + "curves = ['c']\n", "in (K_theta, K_psi)"),
    (
        "model = 'basic-freeplay'\n" + MAP + "model = 'basic'\n[analysis.params]\ndelta = 0.1\n",
        "(m).params.delta",
    ),
]


@pytest.mark.parametrize(("text", "fragment"), BAD)
def test_bad_problem_files_are_one_line(cli, tmp_path, text, fragment):
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_problem_file(path)
    assert fragment in str(info.value) and str(path) in str(info.value)
    assert_one_line_error(cli("run", path, "-o", tmp_path / "out"), fragment)
    assert not (tmp_path / "out").exists()  # nothing runs before the whole file is checked


def test_failed_start_keeps_earlier_analyses(cli, tmp_path):
    good = continuation_problem(FOLD, "good", "mu", (-1, 2), "start = [1.0]")
    bad = continuation_analysis("bad", "mu", (-1, 2), "start = [1.0]", "params = { mu = -0.5 }")
    path = write(tmp_path, good + bad)
    run = cli("run", path, "-o", tmp_path / "out")
    assert_one_line_error(run, "no equilibrium found")
    summary, arrays = io.read_results(tmp_path / "out")
    assert [a["id"] for a in summary["analyses"]] == ["good"] and arrays


def test_simulation_on_the_hopf_cycle_with_a_poincare_section(cli, tmp_path):
    """On the limit cycle r = sqrt(mu) = 1 of the Hopf normal form (omega = 2): x = cos 2t, z = sin 2t,
    so z = 0 is crossed upwards at t = k pi."""
    problem = write(
        tmp_path,
        f"""
        model = "{HOPF}"
        [params]
        mu = 1.0
        [[analysis]]
        id = "cycle"
        kind = "simulate"
        start = [1.0, 0.0]
        t_end = 10.0
        n = 501
        section = {{state = "z", value = 0.0, direction = 1}}
        rtol = 1e-11
        atol = 1e-13
        [[panel]]
        analysis = "cycle"
        plot = "phase-plane"
        x = "x"
        y = "z"
        [[panel]]
        analysis = "cycle"
        plot = "poincare"
        """,
    )
    out = tmp_path / "out"
    run = cli("run", problem, "-o", out)
    assert run.code == 0, run.err
    arrays = np.load(out / "simulate_cycle.npz")
    t = arrays["t"]
    assert np.allclose(arrays["x"], np.cos(2 * t), atol=1e-8) and np.allclose(
        arrays["z"], np.sin(2 * t), atol=1e-8
    )
    crossings = arrays["t_cross"]
    assert np.allclose(crossings[crossings > 1e-9], np.pi * np.arange(1, 4), atol=1e-8)
    record = json.loads((out / "summary.json").read_text())["analyses"][0]
    assert record["final_state"]["x"] == pytest.approx(np.cos(20.0), abs=1e-8)


@pytest.mark.parametrize(
    ("table", "fragment"),
    [
        ('section = {state = "q", value = 0.0}', "no state 'q'"),
        ('section = {state = "x", direction = 2}', "direction"),
        ('method = "Euler"', "Radau"),
    ],
)
def test_bad_simulation_is_one_line(cli, tmp_path, table, fragment):
    problem = write(
        tmp_path,
        f'model = "{HOPF}"\n[[analysis]]\nid = "s"\nkind = "simulate"\nstart = [1.0, 0.0]\n'
        f"t_end = 1.0\n{table}\n",
    )
    assert_one_line_error(cli("run", problem), fragment)


def test_curve_analysis_continues_folds_of_cycles(cli, tmp_path):
    """Bautin: the LPC of the cycle family from the subcritical Hopf point, continued in (mu, beta),
    lies on mu = -beta^2 / 4 with period pi."""
    problem = write(tmp_path, bautin_folds_problem((-0.3, 0.2), (0.3, 0.8)))
    out = tmp_path / "out"
    run = cli("run", problem, "-o", out)
    assert run.code == 0, run.err
    summary = json.loads((out / "summary.json").read_text())
    (curve,) = [b for b in summary["branches"] if b["kind"] == "LPC"]
    arrays = np.load(out / curve["arrays"])
    assert np.allclose(arrays["mu"], -(arrays["beta"] ** 2) / 4, atol=1e-7)
    assert np.allclose(arrays["period"], np.pi, rtol=1e-7)
    assert arrays["beta"].min() == pytest.approx(0.3) and arrays["beta"].max() == pytest.approx(0.8)


FREEPLAY_HEAD = """
        model = "basic-freeplay"
        [params]
        K_psi = 0.2
        delta_deg = 0.1"""  # a problem file's head (dedented with its analyses by write)


def test_a_map_of_another_model_shaded_under_a_bifurcation_panel(tmp_path):
    """A map with its own ``model`` (the linear basic model under basic-freeplay, as figure 14 draws
    figure 7a) is that model's map: the file's freeplay parameters are dropped, K_psi kept."""
    from flutter_casadi import linear, load_model
    from flutter_casadi.studies.run import run_problem

    path = write(
        tmp_path,
        FREEPLAY_HEAD
        + """
        [[analysis]]
        id = "eq"
        kind = "continuation"
        param = "K_theta"
        range = [0.2, 0.5]
        start = [0.0019, 0.0004, 0.0, 0.0]
        mirror = false
        params = { K_theta = 0.4 }
        [[analysis]]
        id = "linear"
        kind = "map"
        model = "basic"
        x = "K_theta"
        x_range = [0.0, 1.0]
        y = "C_psi"
        y_range = [0.0005, 0.002]
        n = [6, 4]
        [[panel]]
        analysis = ["linear", "eq"]
        plot = "bifurcation"
        x = "K_theta"
        y = "theta"
        """,
    )
    problem = load_problem_file(path)
    assert problem.analysis("linear").params == {"K_psi": 0.2}
    result = run_problem(path, tmp_path / "out")
    expected = linear.stability_map(
        load_model("basic"),
        "K_theta",
        np.linspace(0, 1, 6),
        "C_psi",
        np.linspace(5e-4, 2e-3, 4),
        {"K_psi": 0.2},
    )
    np.testing.assert_array_equal(result.results["linear"].codes, expected.codes)
    assert 0 < np.count_nonzero(expected.codes) < expected.codes.size  # both regions on the grid
    assert result.figure.is_file()


def test_a_continuation_of_another_model_and_its_curve_meet_the_linear_bogdanov_takens_point(tmp_path):
    """A continuation with its own ``model`` (the linear basic model under basic-freeplay, as figure 14
    draws its divergence boundary) continues that model, and its curves do too: the pitchfork curve
    of the origin meets the Hopf curve at the double zero eigenvalue of the 2-DoF system. There
    ``det K = 0`` and the characteristic polynomial's linear coefficient
    ``c (K11 + K22) - 2 I_x Omega q A2'`` vanishes (``c`` the equal damping terms, ``q = (N/2) K_a R``),
    so ``K_ii = q a A1' + (S -+ sqrt(S^2 + 4 (q A2')^2)) / 2`` with ``S = 2 I_x Omega q A2' / c``:
    closed form from the coefficients of basic-model.md."""
    from flutter_casadi.studies.run import run_problem

    path = write(
        tmp_path,
        FREEPLAY_HEAD
        + """
        [[analysis]]
        id = "origin-linear"
        kind = "continuation"
        model = "basic"
        param = "K_theta"
        range = [0.0, 0.2]
        params = { K_theta = 0.1, K_psi = 0.3 }
        switch = false
        [[analysis]]
        id = "divergence"
        kind = "curve"
        source = "origin-linear"
        points = ["BP"]
        second = "K_psi"
        range = [0.0, 1.0]
        second_range = [0.0, 1.0]
        """,
    )
    result = run_problem(path, tmp_path / "out")
    (bp,) = result.results["origin-linear"][0].special_of("BP")
    assert bp.params["K_theta"] == pytest.approx(0.0359815444, abs=1e-9)  # basic-model.md
    (curve,) = result.results["divergence"]
    (bt,) = curve.special_of("BT")
    q, a, a1p, a2p, a3 = 0.99920335, 0.25, 0.18641598, 0.05183581, 0.02475763
    damping = 0.001 + q * (a3 + a**2 * a1p) / 40.0
    s = 2 * 0.000103 * 40.0 * q * a2p / damping
    root = np.sqrt(s**2 + 4 * (q * a2p) ** 2)
    assert bt.params["K_theta"] == pytest.approx(q * a * a1p + (s - root) / 2, abs=1e-7)
    assert bt.params["K_psi"] == pytest.approx(q * a * a1p + (s + root) / 2, abs=1e-7)


@pytest.mark.parametrize(("second", "refused"), [("K_q2", False), ("K_psi", True)])
def test_a_curve_takes_its_parameters_from_its_sources_model(tmp_path, second, refused):
    """A curve continues its source's model, so its second parameter is checked against that model:
    under basic-freeplay, a curve of a gimballed continuation may run in the gimballed model's K_q2,
    not in the basic model's K_psi (which the gimballed model lacks)."""
    from flutter_casadi.errors import InputError
    from flutter_casadi.studies.problem_file import load_problem_file

    path = write(
        tmp_path,
        FREEPLAY_HEAD
        + f"""
        [[analysis]]
        id = "wing"
        kind = "continuation"
        model = "gimballed"
        param = "K_p"
        range = [0.2, 2.0]
        [[analysis]]
        id = "hopf"
        kind = "curve"
        source = "wing"
        points = ["HB"]
        second = "{second}"
        second_range = [0.1, 1.5]
        """,
    )
    if refused:
        with pytest.raises(InputError, match="K_psi"):
            load_problem_file(path)
        return
    curve = load_problem_file(path).analysis("hopf")
    assert curve.options["second"] == "K_q2"
    assert not {"K_psi", "delta", "eps_ratio"} & set(curve.params)  # the file's, which the source lacks


@pytest.mark.parametrize(("within", "n_curves"), [([-0.1, 0.1], 1), ([0.5, 1.0], 0)])
def test_curve_within_picks_points_by_their_first_parameter(tmp_path, within, n_curves):
    """The Hopf normal form's HB at mu = 0 is continued in (mu, w) only when ``within`` holds it."""
    from flutter_casadi.studies.run import run_problem

    path = write(
        tmp_path,
        continuation_problem(HOPF, "eq", "mu", (-1.0, 1.0))
        + f"""
        [[analysis]]
        id = "hb"
        kind = "curve"
        source = "eq"
        points = ["HB"]
        within = {within}
        second = "w"
        second_range = [1.0, 3.0]
        """,
    )
    curves = run_problem(path, tmp_path / "out").results["hb"]
    assert len(curves) == n_curves
    for c in curves:
        np.testing.assert_allclose(c.column("mu"), 0.0, atol=1e-10)  # HB at mu = 0 for every w
        assert c.column("w").min() == pytest.approx(1.0) and c.column("w").max() == pytest.approx(3.0)


def test_homoclinic_curve_of_the_lorenz_explosion(tmp_path):
    """The Lorenz family's HOM (r = 13.9266 at b = 8/3) continued at its period in (r, b) as a curve
    analysis does: a HOM curve through the HOM point out to both ends of the b range, its estimated
    error within the families' HOM tolerance throughout."""
    from support import R_HOM, hopf_start, lorenz

    from flutter_casadi.core.continuation import Settings
    from flutter_casadi.core.curves import CurvePlane
    from flutter_casadi.periodic.families import continue_orbits
    from flutter_casadi.periodic.problem import HOM_TOL
    from flutter_casadi.studies.analyses import run_curves

    model = lorenz()
    branch = continue_orbits(
        hopf_start(model, 40), 5.0, 30.0, settings=Settings(ds=0.05, ds_max=1.0, max_steps=400)
    )
    hom = branch.special[-2]
    assert hom.type == "HOM" and hom.params["r"] == pytest.approx(R_HOM, abs=1e-3)
    free, ranges = ["r", "b"], [(5.0, 30.0), (2.5, 2.8)]
    with pytest.raises(InputError, match="linear scales only"):
        run_curves(model, [branch], ["HOM"], CurvePlane(free, ranges, scales=("linear", "log")))
    (curve,) = run_curves(model, [branch], ["HOM"], CurvePlane(free, ranges, marks=[2.6]), adapt_every=3)
    assert curve.kind == "HOM" and curve.parameters == ["r", "b"]
    b, r = curve.column("b"), curve.column("r")
    assert b.min() == pytest.approx(2.5) and b.max() == pytest.approx(2.8)
    (uz,) = curve.special_of("UZ")
    assert uz.params["b"] == pytest.approx(2.6, abs=1e-10)
    assert np.all(curve.column("period") >= hom.data["period"] * (1 - 1e-12))
    assert np.all(curve.arrays()["homoclinic_error"] <= HOM_TOL * (1 + r))
    order = np.argsort(b)
    assert np.interp(8 / 3, b[order], r[order]) == pytest.approx(hom.params["r"], abs=1e-4)


def test_overrides_change_analysis_keys_before_the_checks(tmp_path):
    path = write(tmp_path, STUDY)
    problem = load_problem_file(path, {"eq": {"settings": {"ds": 0.01}, "marks": [0.25]}, "sweep": {"n": 5}})
    eq = problem.analysis("eq").options
    assert eq["settings"] == {"max_steps": 500, "ds": 0.01} and eq["marks"] == [0.25]  # merged, replaced
    assert problem.analysis("sweep").options["n"] == 5
    with pytest.raises(InputError, match="override of analysis 'nosuch': no such analysis"):
        load_problem_file(path, {"nosuch": {"n": 5}})
    with pytest.raises(InputError, match=r"\(sweep\).n: expected an integer >= 2"):
        load_problem_file(path, {"sweep": {"n": 1}})


def test_monodromy_checks_the_cycles_and_classification_repeats_a_simulation(cli, tmp_path):
    """Hopf normal form: at mu = 0.25 the cycle's integrated multipliers are 1 and exp(-2 mu T) as the
    collocation's; the simulation repeated over mu settles on the cycle (period 1, exponent 0) for
    mu > 0 and spirals in (exponent mu) for mu < 0."""
    cycles = ["params = {mu = -0.25}", "periodic = true", "marks = [0.25]", "monodromy = true"]
    problem = write(
        tmp_path,
        continuation_problem(HOPF, "eq", "mu", (-0.5, 0.5), *cycles)
        + """
        [[analysis]]
        id = "run"
        kind = "simulate"
        params = {mu = 0.25}
        start = [0.1, 0.0]
        t_end = 80.0
        transient = 40.0
        n = 201
        method = "cvodes"
        section = {state = "z", value = 0.0, direction = 1}
        lyapunov = true
        lyapunov_interval = 1.0
        [[analysis]]
        id = "motions"
        kind = "classification"
        simulation = "run"
        param = "mu"
        values = [-0.3, 0.25]
        """,
    )
    out = tmp_path / "out"
    run = cli("run", problem, "-o", out)
    assert run.code == 0, run.err
    summary = json.loads((out / "summary.json").read_text())
    eq, _, motions = summary["analyses"]
    (uz,) = [r for r in json.loads((out / eq["monodromy"]).read_text())["eq"] if r["type"] == "UZ"]
    assert uz["mu"] == pytest.approx(0.25) and uz["closure"] < 1e-6
    assert uz["trivial"] == pytest.approx([1.0, 0.0], abs=1e-6)
    assert uz["largest_other_moduli"] == pytest.approx([np.exp(-2 * 0.25 * np.pi)], rel=1e-5)
    assert uz["collocation_largest_moduli"] == pytest.approx([1.0, np.exp(-0.5 * np.pi)], rel=1e-4)
    records = json.loads((out / motions["file"]).read_text())["records"]
    assert motions["file"] == "classification_motions.json" and [r["mu"] for r in records] == [-0.3, 0.25]
    inward, cycle = records
    assert inward["exponent"] == pytest.approx(-0.3, abs=0.02)
    assert cycle["kind"] == "period-1" and abs(cycle["exponent"]) < 3 * cycle["resolution"]
    assert cycle["max_abs"]["x"] == pytest.approx(0.5, rel=1e-4)  # the largest of the samples
    assert [m["kind"] for m in motions["motions"]] == [inward["kind"], "period-1"]
    assert summary["plots"] and (out / summary["plots"][0]).stat().st_size > 10_000


def test_classification_needs_a_simulation_with_an_exponent(tmp_path):
    path = write(
        tmp_path,
        f'model = "{HOPF}"\n[[analysis]]\nid = "s"\nkind = "simulate"\nstart = [1.0, 0.0]\nt_end = 1.0\n'
        '[[analysis]]\nid = "c"\nkind = "classification"\nsimulation = "s"\nparam = "mu"\nvalues = [1.0]\n',
    )
    with pytest.raises(InputError, match="no earlier simulate analysis with a section and lyapunov"):
        load_problem_file(path)
