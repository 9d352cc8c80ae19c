"""Right-hand side and state Jacobian of basic-freeplay at a batch of points (the 400 x 4 Gauss points
of a collocation mesh): numpy by hand, CasADi's SX virtual machine, generated C of CasADi's map through
``casadi.external``, generated C as the solver path evaluates kernels
(:class:`flutter_casadi.core.codegen.MappedKernel`: parameter-only terms computed once a call, no
copies of the parameters per point), and a hand-written C loop as the floor; plus the VM against
generated C for gimballed-freeplay, where the right-hand side is 3.6x larger.

Every CasADi variant is called through :class:`flutter_casadi.core.evaluation.Evaluator` or
``MappedKernel`` (no numpy-to-DM conversion), so the rows compare evaluation, not call overhead; one
extra row shows a plain call.
"""

from __future__ import annotations

import ctypes
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from benchmarks.timing import Row, compare
from flutter_casadi.core import codegen
from flutter_casadi.core.evaluation import Evaluator
from flutter_casadi.model.library import load_model
from flutter_casadi.model.library.basic import aerodynamic_integrals
from flutter_casadi.model.stiffness import atan_freeplay

POINTS = 1600
PARAMS = (
    "R",
    "Omega",
    "V",
    "a",
    "N",
    "c",
    "I_x",
    "I_n",
    "C_theta",
    "K_theta",
    "C_psi",
    "K_psi",
    "rho",
    "cl_alpha",
    "delta",
    "eps_ratio",
)  # fmt: skip  (the order floor.c assumes)


def _coefficients(p: dict) -> tuple:
    """The parameter-only terms: damping C, stiffness K (pitch freeplay left out), 1/I_n, d, e."""
    c = aerodynamic_integrals(p)
    q, a = c["q"], p["a"]
    damp, gyro = q * (c["A3"] + a**2 * c["A1p"]) / p["Omega"], p["I_x"] * p["Omega"]
    C = np.array([[p["C_theta"] + damp, -gyro], [gyro, p["C_psi"] + damp]])
    K = np.array([[-q * a * c["A1p"], q * c["A2p"]], [-q * c["A2p"], p["K_psi"] - q * a * c["A1p"]]])
    return C, K, 1 / p["I_n"], p["delta"], p["eps_ratio"] * p["delta"]


def numpy_rhs(p: dict, y: np.ndarray) -> np.ndarray:
    """basic-freeplay ``f`` by hand, vectorised over the columns of ``y`` (4 x n)."""
    C, K, inv, d, e = _coefficients(p)
    force = C @ y[2:] + K @ y[:2]
    force[0] += atan_freeplay(y[0], p["K_theta"], d, e)
    return np.vstack([y[2:], -force * inv])


def numpy_jacobian(p: dict, y: np.ndarray) -> np.ndarray:
    """basic-freeplay ``f_y`` by hand at the columns of ``y``: ``(n, 4, 4)``."""
    C, K, inv, d, e = _coefficients(p)
    s, t = (y[0] + d) / e, (y[0] - d) / e
    slope = p["K_theta"] / np.pi * (np.pi - np.arctan(s) + np.arctan(t) - s / (1 + s * s) + t / (1 + t * t))
    J = np.zeros((y.shape[1], 4, 4))
    J[:, 0, 2] = J[:, 1, 3] = 1.0
    J[:, 2:, :2] = -K * inv
    J[:, 2:, 2:] = -C * inv
    J[:, 2, 0] -= slope * inv
    return J


FLOOR_FLAGS = ("-O3", *codegen.FLAGS)  # as MappedKernel's libraries are compiled


def _floor_library(directory: Path) -> ctypes.CDLL:
    source = Path(__file__).with_name("floor.c")
    library = directory / "floor.so"
    command = ["cc", *FLOOR_FLAGS, "-shared", "-fPIC", str(source), "-o", str(library), "-lm"]
    subprocess.run(command, check=True)
    lib = ctypes.CDLL(str(library))
    pointer = ctypes.POINTER(ctypes.c_double)
    for fn in (lib.rhs, lib.jacobian, lib.rhs_atan2, lib.jacobian_atan2):
        fn.argtypes, fn.restype = [pointer, pointer, pointer, ctypes.c_int], None
    return lib


def _mapped(model, jacobian: bool) -> ca.Function:
    """``(Y, p) -> f`` or ``-> [f_y(y_1), ..., f_y(y_n)]`` (dense 4 x 4 blocks side by side)."""
    kernel = _kernel(model, jacobian)
    return kernel.map(f"{kernel.name()}_map", "serial", POINTS, [1], [])  # p shared by all points


def _points_layout(values, jacobian: bool) -> np.ndarray:
    """A mapped CasADi output laid out as :func:`numpy_rhs` (4 x n) or :func:`numpy_jacobian` (n x 4 x 4)."""
    v = np.asarray(values)
    return v.reshape(v.shape[0], POINTS, -1).transpose(1, 0, 2) if jacobian else v


def _rows(group: str, runs: dict, budget: float, reference: str) -> list[Row]:
    times = compare(runs, budget)
    return [
        Row(group, k, t / POINTS, "point", "reference" if k == reference else "") for k, t in times.items()
    ]


def _kernel(model, jacobian: bool) -> ca.Function:
    """``(y, p) -> f`` or ``-> f_y`` (dense) at one point."""
    y, p = model.symbols
    out = ca.densify(ca.jacobian(model.expression, y)) if jacobian else model.expression
    return ca.Function("f_y" if jacobian else "f", [y, p], [out])


SOLVER_PATH = "generated C, solver path (MappedKernel)"


def _casadi_runs(model, jacobian: bool, Y: np.ndarray, p: np.ndarray) -> dict:
    """VM and generated C through Evaluators (checked to agree to 1e-13; the solver path's bitwise),
    and the VM's plain call."""
    vm = _mapped(model, jacobian)
    expected = np.asarray(vm(Y, p))
    runs = {}
    for label, fn in (
        ("CasADi SX VM", vm),
        ("generated C of CasADi's map (external)", codegen.compiled(vm, order=0)),
    ):
        ev = Evaluator(fn)
        np.testing.assert_allclose(ev(Y, p)[0], expected, rtol=1e-13, atol=1e-13 * abs(expected).max())
        runs[label] = lambda ev=ev: ev(Y, p)
    mapped = codegen.MappedKernel(_kernel(model, jacobian), shared=[1])
    if mapped.compiled:
        np.testing.assert_array_equal(mapped(Y, p)[0], expected)
        runs[SOLVER_PATH] = lambda: mapped(Y, p)
    runs["CasADi SX VM, plain call with numpy"] = lambda: vm(Y, p)
    return runs


def run(budget: float = 0.3) -> list[Row]:
    """The evaluation rows (seconds per point)."""
    model = load_model("basic-freeplay")
    assert model.param_names == PARAMS, "floor.c assumes the parameter order of basic-freeplay"
    p_vec = model.parameter_vector({"K_psi": 0.3, "K_theta": 0.15})
    p = model.parameter_dict(p_vec)
    rng = np.random.default_rng(0)
    Y = np.asfortranarray(rng.normal(size=(4, POINTS)) * np.array([[2e-3], [1e-3], [1e-2], [1e-2]]))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        lib = _floor_library(Path(tmp))
        pointer = ctypes.POINTER(ctypes.c_double)
        y_flat = np.ravel(Y, order="F")
        cases = (
            ("rhs", False, (lib.rhs, lib.rhs_atan2), np.zeros(4 * POINTS), numpy_rhs),
            ("Jacobian f_y", True, (lib.jacobian, lib.jacobian_atan2), np.zeros(16 * POINTS), numpy_jacobian),
        )
        for what, jacobian, (floor, floor_atan2), out, by_hand in cases:
            args = (
                p_vec.ctypes.data_as(pointer),
                y_flat.ctypes.data_as(pointer),
                out.ctypes.data_as(pointer),
            )
            expected = by_hand(p, Y)
            for fn in (floor, floor_atan2):
                fn(*args, POINTS)
                c_values = (
                    out.reshape(POINTS, 4).T if not jacobian else out.reshape(POINTS, 4, 4).transpose(0, 2, 1)
                )
                np.testing.assert_allclose(c_values, expected, rtol=1e-10, atol=1e-10 * abs(expected).max())
            model_values = _points_layout(_mapped(model, jacobian)(Y, p_vec), jacobian)
            np.testing.assert_allclose(expected, model_values, rtol=1e-10, atol=1e-10 * abs(expected).max())
            runs = _casadi_runs(model, jacobian, Y, p_vec)
            runs["numpy by hand (vectorised)"] = lambda f=by_hand: f(p, Y)
            runs["hand-written C loop (floor)"] = lambda f=floor, a=args: f(*a, POINTS)
            runs["hand-written C loop, the model's atan2 form"] = lambda f=floor_atan2, a=args: f(*a, POINTS)
            rows += _rows(
                f"basic-freeplay {what}, {POINTS} points", runs, budget, "hand-written C loop (floor)"
            )
    return rows + _gimballed(budget)


def _gimballed(budget: float) -> list[Row]:
    model = load_model("gimballed-freeplay")
    p = model.parameter_vector()
    Y = np.random.default_rng(1).normal(size=(model.n_states, POINTS)) * 1e-3
    rows = []
    for what, jacobian in (("rhs", False), ("Jacobian f_y", True)):
        runs = _casadi_runs(model, jacobian, Y, p)
        rows += _rows(f"gimballed-freeplay {what}, {POINTS} points", runs, budget, "CasADi SX VM")
    return rows
