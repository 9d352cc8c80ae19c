"""Generated C: the model library built by its own Makefile agrees with Python to 1e-12; compiled()
agrees with the original Function to 1e-13 and is cached; without a compiler everything falls back."""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
import warnings

import casadi as ca
import numpy as np
import pytest
from support import MODELS

from flutter_casadi.core import codegen
from flutter_casadi.core.evaluation import Evaluator
from flutter_casadi.equilibria.problem import EquilibriumProblem
from flutter_casadi.model.library import BUILTIN, load_model
from flutter_casadi.model.ode import ModelError

needs_cc = pytest.mark.skipif(shutil.which("cc") is None or shutil.which("make") is None, reason="no cc/make")
LIBRARY_MODELS = ["basic", *sorted(name for name in BUILTIN if name.endswith("freeplay"))]
LINE = re.compile(r"^(y|f|f_y|f_p)\[(\d+)\](?:\[(\d+)\])? = (\S+)")


@pytest.fixture(scope="module", autouse=True)
def private_cache(tmp_path_factory):
    """Every compilation of this module goes to a fresh cache directory."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(codegen.CACHE_ENV, str(tmp_path_factory.mktemp("codegen-cache")))
        mp.delenv(codegen.DISABLE_ENV, raising=False)
        yield


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """``built(name) -> (model, directory)``: the library written and built by ``make -C``, once."""
    done = {}

    def build(name: str):
        if name not in done:
            directory = tmp_path_factory.mktemp(codegen.c_identifier(name))
            model = load_model(name)
            codegen.write_library(model, directory)
            subprocess.run(["make", "-C", str(directory)], check=True, capture_output=True)
            done[name] = model, directory
        return done[name]

    return build


def run_example(directory, state=None) -> dict[str, np.ndarray]:
    """The numbers ``./example`` prints, as arrays ``y``, ``f``, ``f_y``, ``f_p``."""
    argv = [str(directory / "example"), *(repr(float(v)) for v in (state if state is not None else []))]
    out = subprocess.run(argv, check=True, capture_output=True, text=True).stdout
    entries: dict[str, dict] = {}
    for line in out.splitlines():
        name, i, j, value = LINE.match(line).groups()
        entries.setdefault(name, {})[(int(i), int(j or 0))] = float(value)
    arrays = {}
    for name, values in entries.items():
        shape = tuple(max(k[d] for k in values) + 1 for d in (0, 1))
        a = np.zeros(shape)
        for k, v in values.items():
            a[k] = v
        arrays[name] = a[:, 0] if name in ("y", "f") else a
    return arrays


def assert_close(actual, expected, rtol: float) -> None:
    """Relative agreement, entries far below the array's magnitude compared against that magnitude."""
    expected = np.asarray(expected, float)
    scale = float(np.max(np.abs(expected))) if expected.size else 0.0
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=rtol * scale)


@needs_cc
@pytest.mark.parametrize("name", LIBRARY_MODELS)
def test_example_program_matches_the_python_model(built, name):
    model, directory = built(name)
    rng = np.random.default_rng(1)
    p = model.parameter_vector()
    for state in (None, 0.002 * rng.normal(size=model.n_states), 0.05 * rng.normal(size=model.n_states)):
        c = run_example(directory, state)
        y = 0.001 * np.arange(1, model.n_states + 1) if state is None else state
        np.testing.assert_array_equal(c["y"], y)
        f_y, f_p = (np.array(J) for J in model.jacobian(y, p))
        assert_close(c["f"], model(y, p), 1e-12)
        assert_close(c["f_y"], f_y, 1e-12)
        assert_close(c["f_p"], f_p, 1e-12)


@needs_cc
@pytest.mark.parametrize("name", LIBRARY_MODELS)
def test_library_from_ctypes_and_casadi_and_without_machine_paths(built, name, tmp_path_factory):
    model, directory = built(name)
    cname = codegen.c_identifier(name)
    lib = ctypes.CDLL(str(directory / f"lib{cname}.so"))
    pointer = ctypes.POINTER(ctypes.c_double)
    lib_f = getattr(lib, f"{cname}_f")
    lib_f.argtypes, lib_f.restype = [pointer] * 3, ctypes.c_int
    datum = np.array((ctypes.c_double * len(model.params)).in_dll(lib, f"{cname}_datum"))
    np.testing.assert_array_equal(datum, model.parameter_vector())
    y, dydt = np.linspace(-0.01, 0.02, model.n_states), np.zeros(model.n_states)
    assert lib_f(*(a.ctypes.data_as(pointer) for a in (y, datum, dydt))) == 0
    assert_close(dydt, model(y, datum), 1e-12)
    external = ca.external(f"{cname}_casadi_f_y", str(directory / f"lib{cname}.so"))
    assert_close(np.array(external(y, datum)), np.array(model.jacobian(y, datum)[0]), 1e-12)
    for path in directory.iterdir():
        if path.suffix in (".c", ".h", ".md") or path.name == "Makefile":
            text = path.read_text()
            assert str(directory) not in text and str(tmp_path_factory.getbasetemp()) not in text, path


def test_c_identifier():
    assert codegen.c_identifier("basic-freeplay") == "basic_freeplay"
    assert codegen.c_identifier("9 dof") == "m_9_dof"


def test_command_reports_the_build_step_and_rejects_unknown_models(tmp_path):
    text = codegen.command("basic-freeplay", tmp_path)
    assert f"make -C {tmp_path}" in text and (tmp_path / "basic_freeplay.h").is_file()
    with pytest.raises(ModelError, match="unknown model"):
        codegen.command("no-such-model", tmp_path / "x")


@pytest.fixture(scope="module")
def problem():
    return EquilibriumProblem(load_model("basic-freeplay"), "K_theta", {"K_psi": 0.3})


@needs_cc
def test_compiled_residual_agrees_to_1e13_with_exact_jacobians(problem):
    G = codegen.compiled(problem.residual)
    assert G.is_a("External")
    data = np.zeros(0)
    u = np.array([0.0021, -0.0007, 0.013, -0.02, 0.15])
    assert_close(np.array(G(u, data)).ravel(), problem.G(u), 1e-13)
    for sym in (ca.SX, ca.MX):  # ca.jacobian through the external uses its compiled jac_G
        us = sym.sym("u", problem.n_unknowns)
        J = ca.Function("J", [us, sym.sym("d", 0)], [ca.jacobian(G(us, sym.sym("d", 0)), us)])
        assert_close(np.array(J(u, data)), problem.G_u(u).toarray(), 1e-13)
    G_c, G_u_c = codegen.compiled_pair(problem.residual, problem.jacobian)
    (value,), (jac,) = Evaluator(G_c)(u, data), Evaluator(G_u_c)(u, data)
    assert_close(value, problem.G(u), 1e-13)
    assert jac.shape == (4, 5) and abs(jac - problem.G_u(u)).max() <= 1e-13 * abs(problem.G_u(u)).max()


def test_evaluator_outputs_and_input_checks():
    x = ca.SX.sym("x", 3)
    F = ca.Function("F", [x], [x * 2, ca.jacobian(ca.sin(x), x), ca.densify(ca.horzcat(x, x))])
    column, sparse, dense = Evaluator(F)(np.array([0.0, 1.0, 2.0]))
    np.testing.assert_array_equal(column, [0.0, 2.0, 4.0])
    np.testing.assert_allclose(sparse.toarray(), np.diag(np.cos([0.0, 1.0, 2.0])), rtol=1e-15)
    np.testing.assert_array_equal(dense, [[0, 0], [1, 1], [2, 2]])
    with pytest.raises(ValueError, match="needs 3"):
        Evaluator(F)(np.zeros(2))


@needs_cc
def test_second_call_compiles_nothing(monkeypatch):
    x = ca.SX.sym("x", 2)
    F = ca.Function("cached", [x], [ca.exp(x) * 3.25])
    before = codegen.compilations()
    first = codegen.compiled(F)
    assert codegen.compilations() == before + 1
    library = next(codegen.cache_dir().glob("*/cached.so"))
    mtime = library.stat().st_mtime_ns
    monkeypatch.setattr(codegen, "_loaded", {})  # as a new process would start
    second = codegen.compiled(ca.Function("cached", [x], [ca.exp(x) * 3.25]))
    assert codegen.compilations() == before + 1 and library.stat().st_mtime_ns == mtime
    np.testing.assert_array_equal(np.array(first([1.0, 2.0])), np.array(second([1.0, 2.0])))


def _calls_warn(function: ca.Function, times: int = 2) -> list:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(times):
            assert codegen.compiled(function) is function
    return [w for w in caught if issubclass(w.category, RuntimeWarning)]


@pytest.mark.parametrize("case", ["no compiler", "compile error", "too large"])
def test_fallback_returns_the_original_and_warns_once(monkeypatch, case):
    monkeypatch.setattr(codegen, "_warned", set())
    monkeypatch.delenv("CC", raising=False)
    if case == "no compiler":
        monkeypatch.setenv("PATH", "")
    elif case == "compile error":
        monkeypatch.setenv("CC", "false")
    else:
        monkeypatch.setattr(codegen, "SOURCE_LIMIT", 10)
    x = ca.SX.sym("x")
    caught = _calls_warn(ca.Function(f"fallback_{len(case)}", [x], [x**3 + 1.5]))
    assert len(caught) == 1, [str(w.message) for w in caught]


def test_disabled_by_environment_without_warning(monkeypatch):
    monkeypatch.setattr(codegen, "_warned", set())
    monkeypatch.setenv(codegen.DISABLE_ENV, "0")
    x = ca.SX.sym("x")
    assert _calls_warn(ca.Function("disabled", [x], [x + 1])) == []


def test_model_evaluators_agree_with_the_model():
    model = load_model("basic-freeplay")
    f, jacobian = codegen.model_evaluators(model)
    y, p = np.array([0.0019, -0.001, 0.02, 0.01]), model.parameter_vector({"K_theta": 0.15})
    assert_close(f(y, p)[0], model(y, p), 1e-13)
    for value, expected in zip(jacobian(y, p), model.jacobian(y, p), strict=True):
        assert_close(value, np.array(expected), 1e-13)


# --- generated C in the solver path: the collocation kernels -------------------------------------
def _freeplay_orbit_data(system, rng):
    """A deflected pseudo-orbit on a nonuniform mesh (values at which the kinks of the freeplay act)."""
    from flutter_casadi.periodic.collocation.mesh import Mesh

    lay = system.layout
    points = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, lay.ntst - 1)]))
    mesh = Mesh(points, lay.ncol)
    phase = 2 * np.pi * mesh.nodes[:, None]
    profile = np.deg2rad(0.15) * np.hstack([np.cos(phase), np.sin(phase), -np.sin(phase), np.cos(phase)])
    u = lay.pack(profile + 1e-5 * rng.standard_normal(profile.shape), 0.36, 0.15)
    params = system.model.parameter_vector({"K_psi": 0.3})
    return u, lay.pack_data(mesh, params, profile + 1e-5 * rng.standard_normal(profile.shape))


@pytest.mark.parametrize("generated_c", [True, False])
def test_collocation_assembly_equals_the_symbolic_residual_and_jacobian(monkeypatch, generated_c):
    """The numpy assembly from the (compiled) interval kernel against the SX residual and its
    CasADi Jacobian of the whole, at a random point: to 1e-13 of their magnitude."""
    from flutter_casadi.periodic.collocation.system import CollocationSystem

    if not generated_c:
        monkeypatch.setenv(codegen.DISABLE_ENV, "0")
    system = CollocationSystem(load_model("basic-freeplay"), "K_theta", 9)
    u, data = _freeplay_orbit_data(system, np.random.default_rng(3))
    (G,), (J,) = Evaluator(system.residual)(u, data), Evaluator(system.jacobian)(u, data)
    assert system.numeric.compiled == (generated_c and shutil.which("cc") is not None)
    assert_close(system.numeric.residual(u, data)[0], G, 1e-13)
    J_numeric = system.numeric.jacobian(u, data)[0]
    assert J_numeric.shape == J.shape and abs(J_numeric - J).max() <= 1e-13 * abs(J).max()
    row = np.random.default_rng(4).standard_normal(u.size)
    bordered = system.numeric.bordered_jacobian(u, data, row).toarray()
    np.testing.assert_array_equal(bordered, np.vstack([J_numeric.toarray(), row]))
    blocks = system.jacobian_blocks(u, data)
    lay = system.layout
    rows, cols = lay.n_states * lay.ncol, lay.n_states * (lay.ncol + 1)
    first = J[:rows, :cols].toarray()  # interval 0: its rows and its m + 1 nodes
    assert blocks.shape == (lay.ntst, rows, cols) and abs(blocks[0] - first).max() <= 1e-13 * abs(first).max()


@pytest.mark.parametrize("kind", ["LPC", "PD", "NS"])
@pytest.mark.parametrize("free", [("K_theta",), ("K_theta", "K_psi")])
def test_cycle_bifurcation_assembly_equals_the_symbolic_system(kind, free):
    """The LPC/PD/NS defining systems from the compiled interval kernel against their SX residual and
    CasADi Jacobian, one and two free parameters (the first on a log scale): to 1e-13."""
    from flutter_casadi.periodic.defining_systems import CycleBifurcationSystem

    rng = np.random.default_rng(5)
    scales = ["log", "linear"][: len(free)]
    system = CycleBifurcationSystem(load_model("basic-freeplay"), kind, free, scales, 9, 4)
    x, orbit_data = _freeplay_orbit_data(system.collocation, rng)
    lay = system.layout
    q = [np.log10(0.15), 0.3][: len(free)]
    u = np.concatenate([x[: lay.parameter], q, rng.standard_normal(system.aux_size)])
    data = np.concatenate([orbit_data, rng.standard_normal(system.reference_size)])
    (H,), (J,) = Evaluator(system.residual)(u, data), Evaluator(system.jacobian)(u, data)
    assert system.numeric is not None
    assert_close(system.H(u, data), H, 1e-13)
    J_numeric = system.H_u(u, data)
    assert J_numeric.shape == J.shape == (system.n_equations, system.n_unknowns)
    assert abs(J_numeric - J).max() <= 1e-13 * abs(J).max()


@needs_cc
def test_compiled_and_vm_paths_give_the_same_continuation_points(monkeypatch):
    """An orbit family of the Hopf normal form followed with generated C and with CasADi's VM: the
    same points to 1e-9 (the kernels agree to rounding, but the C path factorises by condensation and
    the VM's by SuperLU, so each corrector stops at another iterate within its tolerance, the residual
    1e-10 relative to its terms)."""
    from flutter_casadi.core.continuation import Settings, continue_branch
    from flutter_casadi.periodic import PeriodicProblem

    model = load_model(str(MODELS / "normal_forms.py") + ":hopf")

    def family(generated_c: bool):
        monkeypatch.setenv(codegen.DISABLE_ENV, "1" if generated_c else "0")
        problem = PeriodicProblem.from_hopf(model, {"mu": 0.0}, "mu", [0, 0], [1, -1j], 2.0, 0.05, ntst=20)
        compiled = problem.system.numeric.compiled
        settings = Settings(ds=0.05, ds_max=0.1, max_steps=12)
        branch = continue_branch(problem, problem.start, problem.start_direction, settings)
        return compiled, np.array([p.u for p in branch.points])

    (c_compiled, c_points), (vm_compiled, vm_points) = family(True), family(False)
    assert c_compiled and not vm_compiled
    assert c_points.shape == vm_points.shape and c_points.shape[0] == 13
    assert np.max(np.abs(c_points - vm_points)) < 1e-9


@pytest.mark.parametrize("generated_c", [True, False])
def test_mapped_kernel_equals_casadis_map_bitwise(monkeypatch, generated_c):
    """MappedKernel hoists what depends on the shared inputs alone; the numbers are CasADi's map's."""
    if not generated_c:
        monkeypatch.setenv(codegen.DISABLE_ENV, "0")
    model = load_model("basic-freeplay")
    y, p = model.symbols
    x, s = ca.SX.sym("x", 4), ca.SX.sym("s")
    f = ca.Function(
        "mapped_probe", [y, p, x, s], [model.expression * s, ca.jacobian(model.expression, y) @ x]
    )
    kernel = codegen.MappedKernel(f, shared=[1, 3])
    assert kernel.compiled == (generated_c and shutil.which("cc") is not None)
    rng = np.random.default_rng(6)
    for n in (1, 7):
        Y, X = rng.standard_normal((4, n)) * 1e-3, rng.standard_normal((4, n))
        args = (Y, model.parameter_vector({"K_psi": 0.3}), X, np.array([0.7]))
        expected = Evaluator(f.map("reference", "serial", n, [1, 3], []))(*args)
        for got, want in zip(kernel(*args), expected, strict=True):
            assert got.shape == want.shape
            np.testing.assert_array_equal(got, want)
        strided = np.zeros((2 * Y.size,))
        strided[::2] = np.ravel(Y, order="F")  # a non-contiguous view: copied before the C loop reads it
        np.testing.assert_array_equal(kernel(strided[::2], *args[1:])[0], expected[0])
    with pytest.raises(ValueError):
        kernel(np.zeros(3), np.zeros(16), np.zeros(4), np.zeros(1))
