"""Helpers shared by the tests: paths of the repository's problems and test data, the user models of
tests/data/models, the result of a ``flutter-track`` run and the one-line error check."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from flutter_casadi import Model, load_model
from flutter_casadi.periodic import PeriodicProblem

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"
DATA = Path(__file__).resolve().parent / "data"
MODELS = DATA / "models"
# the figure 9 flutter LCO branch by an established continuation code (its source in the file's header)
REFERENCE_LCO = DATA / "basic-freeplay-lco-kpsi0.3.csv"


def user_model(function: str) -> str:
    """The CLI name of a normal-form user model, ``tests/data/models/normal_forms.py:FUNCTION``."""
    return f"{MODELS / 'normal_forms.py'}:{function}"


def model_fixture(name: str) -> Callable[[], Model]:
    """A module-scoped fixture ``model``, the built-in model ``name`` built once for the test module
    that assigns it (``model = model_fixture("basic")``)."""

    @pytest.fixture(scope="module", name="model")
    def built() -> Model:
        return load_model(name)

    return built


def continue_command(
    model: str, param: str, lo: object, hi: object, *options: object, sets: Sequence[str] = ()
) -> list[object]:
    """The arguments of ``flutter-track continue MODEL [--set S ...] --param PARAM --range LO HI``,
    then ``options``."""
    settings = [word for setting in sets for word in ("--set", setting)]
    return ["continue", model, *settings, "--param", param, "--range", lo, hi, *options]


def continuation_analysis(name: str, param: str, bounds: tuple[float, float], *keys: str) -> str:
    """The TOML of a problem file's continuation analysis ``name`` in ``param`` over ``bounds``, then
    the TOML lines ``keys`` (its other keys, or the tables after it)."""
    lo, hi = bounds
    lines = [
        "[[analysis]]",
        f'id = "{name}"',
        'kind = "continuation"',
        f'param = "{param}"',
        f"range = [{lo}, {hi}]",
    ]
    return "\n".join([*lines, *keys]) + "\n"


def continuation_problem(model: str, name: str, param: str, bounds: tuple[float, float], *keys: str) -> str:
    """A problem file on ``model`` of the :func:`continuation_analysis` ``name`` (and the TOML ``keys``)."""
    return f'model = "{model}"\n' + continuation_analysis(name, param, bounds, *keys)


def bautin_folds_problem(
    mu_range: tuple[float, float], beta_range: tuple[float, float], *eq_keys: str
) -> str:
    """A problem file on the Bautin normal form: analysis ``eq``, the equilibria and cycles in ``mu``
    over ``mu_range`` (with the TOML lines ``eq_keys``), and ``folds``, the curve of its LPC points
    in ``(mu, beta)`` over ``beta_range``."""
    folds = [
        "[[analysis]]",
        'id = "folds"',
        'kind = "curve"',
        'source = "eq"',
        'points = ["LPC"]',
        'second = "beta"',
        f"second_range = [{beta_range[0]}, {beta_range[1]}]",
    ]
    return continuation_problem(
        user_model("bautin"), "eq", "mu", mu_range, "periodic = true", *eq_keys, *folds
    )


@dataclass
class Run:
    """Exit code and captured output of one ``flutter-track`` invocation."""

    code: int
    out: str
    err: str

    def summary(self, out_dir: Path) -> dict:
        return json.loads((Path(out_dir) / "summary.json").read_text())


def assert_one_line_error(run: Run, *fragments: str) -> None:
    """Exit code 2, a single stderr line ``flutter-track: error: ...`` containing ``fragments``."""
    lines = run.err.strip().splitlines()
    assert run.code == 2, run.err
    assert len(lines) == 1 and lines[0].startswith("flutter-track: error: "), run.err
    assert "Traceback" not in run.err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


# The Lorenz system at s = 10, b = 8/3: its Hopf point in closed form, r = 470/19, and the homoclinic
# explosion of its origin at r = 13.9265574 (Sparrow, The Lorenz Equations, 1982)
R_HOM = 13.9265574
R_HOPF = 470 / 19


def lorenz() -> Model:
    """The Lorenz system ``x' = s (y - x), y' = x (r - z) - y, z' = x y - b z``."""

    def rhs(y, p):
        x, v, z = y[0], y[1], y[2]
        return [p["s"] * (v - x), x * (p["r"] - z) - v, x * v - p["b"] * z]

    return Model(name="lorenz", states=["x", "y", "z"], params={"s": 10.0, "r": 20.0, "b": 8 / 3}, rhs=rhs)


def hopf_start(model: Model, ntst: int = 60) -> PeriodicProblem:
    """The first orbit of the Lorenz family born at its Hopf point (closed form)."""
    s, b, r = 10.0, 8 / 3, R_HOPF
    c = np.sqrt(b * (r - 1))
    x0 = np.array([c, c, r - 1])
    J = np.array([[-s, s, 0], [r - x0[2], -1, -x0[0]], [x0[1], x0[0], -b]])
    lam, vec = np.linalg.eig(J)
    k = int(np.argmax(lam.imag))
    assert abs(lam[k].real) < 1e-10  # the Hopf point in closed form
    return PeriodicProblem.from_hopf(model, {"r": r}, "r", x0, vec[:, k], lam[k].imag, 1e-2, ntst)


DEADBAND_LCO_PARAMS = {"K_psi": 0.3, "K_theta": 0.15}


def deadband_lco():
    """``(model, simulator, orbit)``: the true-deadband basic model's stable flutter LCO at
    :data:`DEADBAND_LCO_PARAMS`, simulated past its transient (pitch extremes included)."""
    from flutter_casadi.model.library.basic import basic_deadband
    from flutter_casadi.simulation.piecewise import EventDrivenSimulator, periodic_orbit

    model = basic_deadband()
    sim = EventDrivenSimulator(model, DEADBAND_LCO_PARAMS)
    orbit = periodic_orbit(
        model, DEADBAND_LCO_PARAMS, [0.002, 0.0004, 0, 0], transient=20.0, extremes=["theta"], simulator=sim
    )
    return model, sim, orbit
