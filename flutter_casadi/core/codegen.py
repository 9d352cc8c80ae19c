"""Generated C: CasADi Functions compiled by the system C compiler, cached, loaded back; numeric
calls without conversion overhead; and the reusable C library of a model (``flutter-track codegen``).

:func:`compiled` returns an ``external`` Function backed by C from CasADi's ``CodeGenerator`` and
``cc``, holding up to ``order`` levels of its Jacobian chain (``jac_NAME``, ``jac_jac_NAME``),
which ``casadi.external`` loads by name: ``ca.jacobian`` through it (SX or MX) stays exact.
Libraries are cached under :func:`cache_dir`, named by the SHA-256 of source and flags, so a second
run compiles nothing. Without a compiler, on a compile error, or for sources too large to compile
quickly, the original Function comes back with one warning per process. CasADi emits one
straight-line C function (gcc -O2: ~6 s for 240 kB, ~40 s for 1 MB): compile kernels and ``map``
them, not whole collocation residuals. The solver path does so: periodic orbits are evaluated
from a compiled interval kernel (:mod:`flutter_casadi.periodic.collocation.assembly`). The environment switch
``FLUTTER_CASADI_CODEGEN=0`` turns generated C off everywhere (CasADi's VM, no warning).

Numeric calls go through :class:`~flutter_casadi.core.evaluation.Evaluator` (``Function.buffer``): for a
6400-vector about 30x cheaper than a plain call, with sparse outputs as scipy CSC on the cached pattern.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import re
import shutil
import subprocess
import warnings
from collections.abc import Mapping, Sequence
from itertools import accumulate
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..model.ode import Model
from .evaluation import Evaluator

CACHE_ENV = "FLUTTER_CASADI_CACHE"  # overrides the cache directory
DISABLE_ENV = "FLUTTER_CASADI_CODEGEN"  # "0": never compile (CasADi's own evaluation, no warning)
O2_LIMIT = 200_000  # characters of C source compiled at -O2 (mapped kernels -O3); above this -O1
SOURCE_LIMIT = 1_000_000  # above this, compiled() does not compile (see the module docstring)

_warned: set[str] = set()
_loaded: dict[Path, ca.Function] = {}
_count = {"compilations": 0}


def enabled() -> bool:
    """Whether generated C is allowed (``FLUTTER_CASADI_CODEGEN`` is not ``"0"``): part of the key of
    any cache of compiled kernels, so that switching it takes effect."""
    return os.environ.get(DISABLE_ENV) != "0"


# --- compiler and cache -------------------------------------------------------------------
def cache_dir() -> Path:
    """``$FLUTTER_CASADI_CACHE``, else ``$XDG_CACHE_HOME/flutter-casadi``, else ``~/.cache/...``."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "flutter-casadi"


def compiler() -> str | None:
    """The C compiler (``$CC`` or ``cc``) as found on ``PATH`` now, or ``None``."""
    return shutil.which(os.environ.get("CC") or "cc")


def compilations() -> int:
    """How many libraries this process has compiled (cache hits do not count)."""
    return _count["compilations"]


def _warn_once(key: str, message: str) -> None:
    if key not in _warned:
        _warned.add(key)
        warnings.warn(message, RuntimeWarning, stacklevel=3)


def c_identifier(name: str) -> str:
    """``name`` as a C identifier: every other character becomes ``_``; a leading digit gets ``m_``."""
    ident = re.sub(r"\W", "_", name, flags=re.ASCII)
    return f"m_{ident}" if not ident or ident[0].isdigit() else ident


def _renamed(function: ca.Function, name: str) -> ca.Function:
    """``function`` under the C symbol ``name`` (same inputs, outputs and their names)."""
    if function.name() == name:
        return function
    args = function.sx_in() if function.is_a("SXFunction") else function.mx_in()
    return ca.Function(name, args, function.call(args), function.name_in(), function.name_out())


def _derivative_chain(function: ca.Function, order: int) -> list[ca.Function]:
    """``[F, jac_F, jac_jac_F, ...]`` up to ``order`` Jacobians: what ``external`` loads by name."""
    chain = [function]
    for _ in range(order):
        chain.append(chain[-1].jacobian())
    return chain


def c_source(functions: list[ca.Function], file_name: str) -> str:
    """The C source CasADi generates for ``functions`` in one file (``file_name`` sets its prefix)."""
    generator = ca.CodeGenerator(file_name, {"with_header": False})
    for f in functions:
        generator.add(f)
    return generator.dump()


FLAGS = ("-ffp-contract=off", "-fno-semantic-interposition")  # every library's, beside its -O level


def _build(source: str, name: str, cc: str, level: str = "-O2") -> Path:
    """Compile ``source`` into the content-addressed cache (atomically); return the library path.

    ``level`` is the optimisation of sources up to :data:`O2_LIMIT` characters (larger ones: ``-O1``).
    No ``-march=native`` or fast-math: the library computes what CasADi's VM does, bitwise (no fused
    multiply-adds: ``-ffp-contract=off``), and a cache shared between machines stays valid.
    ``-fno-semantic-interposition`` lets the compiler inline CasADi's exported helpers
    (``casadi_sq`` and the like), which a shared library otherwise calls through its PLT.
    """
    optimisation = level if len(source) <= O2_LIMIT else "-O1"
    flags = [optimisation, *FLAGS, "-shared", "-fPIC"]
    key = hashlib.sha256("\0".join([source, *flags, ca.__version__]).encode()).hexdigest()[:24]
    directory = cache_dir() / key
    library = directory / f"{name}.so"
    if library.exists():
        return library
    directory.mkdir(parents=True, exist_ok=True)
    own_c, own_so = (directory / f".{name}.{os.getpid()}{ext}" for ext in (".c", ".so"))  # private names
    own_c.write_text(source)
    try:
        command = [cc, *flags, str(own_c), "-o", str(own_so), "-lm"]
        subprocess.run(command, check=True, capture_output=True, text=True)
        os.replace(own_c, directory / f"{name}.c")  # kept beside the library, for reading
        os.replace(own_so, library)  # a concurrent winner had the same content
    finally:
        own_c.unlink(missing_ok=True)
        own_so.unlink(missing_ok=True)
    _count["compilations"] += 1
    return library


def compiled(function: ca.Function, name: str | None = None, order: int = 1) -> ca.Function:
    """An ``external`` Function equivalent to ``function``, evaluated by compiled C.

    Args:
        function: any CasADi Function (SX or MX) without free variables.
        name: C symbol of the compiled function (default ``function.name()``, made a C identifier).
        order: Jacobians generated with it (0: none, 1: ``jac_NAME``, 2: also ``jac_jac_NAME``).
            Derivatives of the result beyond ``order`` raise in CasADi; give ``order=0`` for
            functions that are only ever evaluated (e.g. a Jacobian that Newton factorises).

    Returns the compiled Function (same inputs, outputs, sparsity and values), or ``function``
    itself, with one warning per process and reason, when there is no C compiler, compilation
    fails, or the source exceeds :data:`SOURCE_LIMIT` characters; and without a warning when the
    environment sets ``FLUTTER_CASADI_CODEGEN=0``.
    """
    if not enabled():
        return function
    cc = compiler()
    if cc is None:
        _warn_once("compiler", "no C compiler (cc) found: generated C disabled, using CasADi's evaluation")
        return function
    symbol = c_identifier(name or function.name())
    too_large = function.is_a("SXFunction") and 20 * function.n_instructions() > SOURCE_LIMIT  # ~24 B each
    source = "" if too_large else c_source(_derivative_chain(_renamed(function, symbol), order), symbol)
    if too_large or len(source) > SOURCE_LIMIT:
        _warn_once(
            f"size:{symbol}",
            f"generated C of {symbol!r} is over {SOURCE_LIMIT / 1e6:g} MB, too large to compile quickly: "
            "using CasADi's evaluation (compile its kernel and map it instead)",
        )
        return function
    try:
        library = _build(source, symbol, cc)
    except (subprocess.CalledProcessError, OSError) as exc:
        detail = (getattr(exc, "stderr", None) or str(exc)).strip().splitlines()
        reason = detail[0] if detail else exc
        _warn_once("compile", f"C compilation failed ({reason}): using CasADi's evaluation")
        return function
    if library not in _loaded:
        _loaded[library] = ca.external(symbol, str(library))
    return _loaded[library]


def compiled_library(source: str, name: str, level: str = "-O3") -> Path | None:
    """The shared library of hand-written C ``source`` (C symbols as the source declares them), built
    and cached as generated code is, for ``ctypes``; ``None`` when ``FLUTTER_CASADI_CODEGEN=0``, without
    a C compiler, or when compilation fails (one warning per process): callers keep a Python path."""
    if not enabled():
        return None
    cc = compiler()
    if cc is None:
        return None
    try:
        return _build(source, c_identifier(name), cc, level)
    except (subprocess.CalledProcessError, OSError) as exc:
        detail = (getattr(exc, "stderr", None) or str(exc)).strip().splitlines()
        _warn_once(f"compile:{name}", f"C compilation of {name} failed ({detail[0] if detail else exc})")
        return None


class _ArrayPointer:
    """A ctypes argument type: a C-contiguous numpy array of :attr:`dtype`, passed as its data pointer
    (the checks of numpy's ``ndpointer`` at half its cost, which counts on calls of microseconds)."""

    dtype: np.dtype

    @classmethod
    def from_param(cls, a: np.ndarray) -> ctypes.c_void_p:
        if type(a) is not np.ndarray or a.dtype != cls.dtype or not a.flags.c_contiguous:
            raise TypeError(f"expected a C-contiguous {cls.dtype} array, got {type(a).__name__}")
        return ctypes.c_void_p(_address(a))


class C_DOUBLES(_ArrayPointer):  # noqa: N801  (a ctypes type, named as numpy's ndpointer types are)
    """ctypes: a float64 array."""

    dtype = np.dtype(np.float64)


class C_INTS(_ArrayPointer):  # noqa: N801
    """ctypes: a C int array."""

    dtype = np.dtype(np.intc)


def loaded_library(
    source: str, name: str, signatures: Mapping[str, tuple[Sequence[Any], Any]]
) -> ctypes.CDLL | None:
    """:func:`compiled_library` of ``source`` loaded by ``ctypes``, each function named in
    ``signatures`` (``{name: (argtypes, restype)}``) typed; ``None`` where there is no library."""
    path = compiled_library(source, name)
    if path is None:
        return None
    library = ctypes.CDLL(str(path))
    for symbol, (argtypes, restype) in signatures.items():
        function = getattr(library, symbol)
        function.argtypes, function.restype = argtypes, restype
    return library


class MappedKernel:
    """``function`` evaluated at many points in one call, in generated C: what
    ``function.map(n, "serial", shared, [])`` computes, without recomputing what depends on the
    shared inputs alone.

    ``MappedKernel(f, shared)(x0, x1, ...)`` takes, for each input of ``f``, ``n`` points' values side
    by side (column-major, as CasADi's map takes them), or the one value of a ``shared`` input, and
    returns one array per output, the points' values side by side: a 2-D array ``(rows, cols n)``
    as :class:`~flutter_casadi.core.evaluation.Evaluator` returns the mapped output (outputs are
    densified). ``n`` is read from the inputs, so one library serves every ``n``.

    The C library holds two CasADi-generated functions, ``pre(shared inputs) -> c`` (the subexpressions
    of the shared inputs alone, :func:`casadi.extract_parametric`) and ``core(inputs, c) -> outputs``
    (common subexpressions merged), and a loop calling ``core`` point by point on the caller's
    arrays: no copies of the shared inputs per point (CasADi's map repeats them), and the same
    operations on the same values as ``f``, so the same numbers bitwise. Without a compiler, with
    generated C disabled, or for a kernel too large to compile quickly (:data:`SOURCE_LIMIT`), it
    evaluates ``f.map`` on CasADi's VM through an Evaluator instead (:attr:`compiled` is False).
    """

    def __init__(self, function: ca.Function, shared: Sequence[int] = ()):
        self.function, self.shared = function, tuple(shared)
        self.name = c_identifier(function.name())
        self._sizes_in = [function.nnz_in(i) for i in range(function.n_in())]
        self._shapes_out = [function.size_out(i) for i in range(function.n_out())]
        self._fallback: dict[int, Evaluator] = {}
        self._views: dict[int, tuple] = {}  # per number of points: each output's slice and shape
        self._inputs = [(k, i in self.shared) for i, k in enumerate(self._sizes_in)]
        per_point = [i for i, k in enumerate(self._sizes_in) if i not in self.shared and k]
        self._first = per_point[0] if per_point else -1  # the input that tells the number of points
        self._out_per_point = sum(rows * cols for rows, cols in self._shapes_out)
        self._addresses = ctypes.c_void_p * max(len(self._sizes_in), 1)  # the C loop's ``in``
        self._library = self._compile()
        self.compiled = self._library is not None

    def _compile(self):
        if not enabled() or not self.function.is_a("SXFunction"):
            return None
        cc = compiler()
        if cc is None:
            _warn_once("compiler", "no C compiler (cc) found: generated C disabled, using CasADi's VM")
            return None
        if 20 * self.function.n_instructions() > SOURCE_LIMIT:
            return None
        f, name = self.function, self.name
        inputs = f.sx_in()
        outputs = [ca.vec(ca.densify(x)) for x in f.call(inputs)]
        if self.shared:
            outputs, symbols, parametric = ca.extract_parametric(
                outputs, ca.vertcat(*[ca.vec(inputs[i]) for i in self.shared])
            )
        else:
            symbols, parametric = [], []
        c = ca.vertcat(*symbols) if symbols else ca.SX(0, 1)
        shared_in = [ca.vec(inputs[i]) for i in self.shared] or [ca.SX(0, 1)]
        pre_out = ca.vertcat(*parametric) if parametric else ca.SX(0, 1)
        pre = ca.Function(f"{name}_pre", shared_in, [pre_out], {"cse": True})
        core = ca.Function(f"{name}_core", [*map(ca.vec, inputs), c], outputs, {"cse": True})
        generator = ca.CodeGenerator(f"{name}_mapped", {"with_header": False})
        generator.add(pre)
        generator.add(core)
        source = generator.dump()
        internal = {
            g.name(): re.search(rf"int {g.name()}\(.*?return (casadi_f\d+)\(", source, re.S).group(1)
            for g in (pre, core)
        }
        shared_args = [f"  arg[{j}] = in[{i}];" for j, i in enumerate(self.shared)] or ["  arg[0] = 0;"]
        offsets = [0, *accumulate(f.nnz_out(i) for i in range(f.n_out()))]
        point_args = [
            f"    arg[{i}] = in[{i}]" + ("" if i in self.shared else f" + k * {k}") + ";"
            for i, k in enumerate(self._sizes_in)
        ] + [f"    res[{i}] = out + n * {offsets[i]} + k * {f.nnz_out(i)};" for i in range(f.n_out())]
        source += _MAP_DRIVER.format(
            name=name,
            pre=internal[pre.name()],
            core=internal[core.name()],
            n_in=f.n_in(),
            n_c=max(c.numel(), 1),
            sz_arg=max(pre.sz_arg(), core.sz_arg(), f.n_in() + 1),
            sz_res=max(pre.sz_res(), core.sz_res(), f.n_out()),
            sz_iw=max(pre.sz_iw(), core.sz_iw(), 1),
            sz_w=max(pre.sz_w(), core.sz_w(), 1),
            pre_args="\n".join(shared_args),
            point_args="\n".join(point_args),
        )
        if len(source) > SOURCE_LIMIT:
            return None
        try:
            path = _build(source, f"{name}_mapped", cc, "-O3")  # a loop over points: -O3 pays
        except (subprocess.CalledProcessError, OSError) as exc:
            detail = (getattr(exc, "stderr", None) or str(exc)).strip().splitlines()
            reason = detail[0] if detail else exc
            _warn_once("compile", f"C compilation failed ({reason}): using CasADi's evaluation")
            return None
        library = ctypes.CDLL(str(path))
        loop = getattr(library, f"{name}_map")
        loop.argtypes = [self._addresses, ctypes.c_void_p, ctypes.c_long]  # addresses as ints: no conversions
        loop.restype = ctypes.c_int
        return library, loop

    def __call__(self, *args: np.ndarray) -> tuple[np.ndarray, ...]:
        if len(args) != len(self._sizes_in):
            raise TypeError(f"{self.name} takes {len(self._sizes_in)} inputs, got {len(args)}")
        arrays = [
            a
            if type(a) is np.ndarray and a.ndim == 1 and a.dtype == np.float64 and a.flags.c_contiguous
            else np.asarray(a, dtype=float).ravel(order="F")  # contiguous: a view or a copy
            for a in args
        ]  # fmt: skip  (column-major data, contiguous, as the C loop reads it)
        n = arrays[self._first].size // self._sizes_in[self._first] if self._first >= 0 else 1
        for i, (k, shared) in enumerate(self._inputs):
            if arrays[i].size != (k if shared else k * n):
                raise ValueError(
                    f"{self.name}: input {i} has {arrays[i].size} entries, not a whole number of points"
                )
        if self._library is None:
            if n not in self._fallback:
                mapped = self.function.map(f"{self.name}_map", "serial", n, list(self.shared), [])
                self._fallback[n] = Evaluator(mapped)
            return self._fallback[n](*arrays)
        views = self._views.get(n)
        if views is None:
            sizes = [rows * cols * n for rows, cols in self._shapes_out]
            offsets = [0, *accumulate(sizes)]
            shapes = [None if cols * n == 1 else (rows, cols * n) for rows, cols in self._shapes_out]
            views = self._views[n] = list(zip(offsets[:-1], offsets[1:], shapes, strict=True))
        block = np.empty(max(self._out_per_point * n, 1))  # every output in one allocation
        if self._library[1](self._addresses(*map(_address, arrays)), _address(block), n):
            raise RuntimeError(f"{self.name}: evaluation failed")
        return tuple(
            block[a:b] if shape is None else block[a:b].reshape(shape, order="F") for a, b, shape in views
        )


def _address(a: np.ndarray) -> int:
    """The address of a contiguous array's data (``ctypes.from_buffer``: a third of ``a.ctypes.data``'s
    cost; read-only and empty arrays take the slow way)."""
    try:
        return ctypes.addressof(ctypes.c_char.from_buffer(a))
    except (TypeError, ValueError, BufferError):
        return a.ctypes.data


_MAP_DRIVER = """
/* {name}_map: {name} at n points; in[i] holds n points side by side, or one value if shared; out
 * holds the outputs one after the other, each its n points side by side. */
CASADI_SYMBOL_EXPORT int {name}_map(const casadi_real **in, casadi_real *out, long n) {{
  const casadi_real *arg[{sz_arg}];
  casadi_real *res[{sz_res}], c[{n_c}], w[{sz_w}];
  casadi_int iw[{sz_iw}];
  long k;
{pre_args}
  res[0] = c;
  if ({pre}(arg, res, iw, w, 0)) return 1;
  arg[{n_in}] = c;
  for (k = 0; k < n; ++k) {{
{point_args}
    if ({core}(arg, res, iw, w, 0)) return 1;
  }}
  return 0;
}}
"""


def compiled_pair(
    residual: ca.Function, jacobian: ca.Function | None = None
) -> tuple[ca.Function, ca.Function]:
    """Compiled ``(G, G_u)`` for numeric evaluation of a residual ``(u, data) -> G``.

    ``G_u(u, data)`` is the exact sparse ``dG/du``; pass ``jacobian`` when the problem has one
    already (it is compiled as given), else it is built from ``residual``. Neither result carries
    derivatives (``order=0``): use them for values, keep ``residual`` for symbolic work.
    """
    if jacobian is None:
        sym = ca.SX if residual.is_a("SXFunction") else ca.MX
        u, data = sym.sym("u", residual.size1_in(0)), sym.sym("data", residual.size1_in(1))
        jacobian = ca.Function(f"{residual.name()}_u", [u, data], [ca.jacobian(residual(u, data), u)])
    return compiled(residual, order=0), compiled(jacobian, order=0)


def model_evaluators(model: Model) -> tuple[Evaluator, Evaluator]:
    """``(f, jacobian)`` of ``model`` for numeric work, compiled when a compiler is present.

    ``f(y, p) -> (dydt,)`` and ``jacobian(y, p) -> (f_y, f_p)``, dense arrays. The parameters are
    an input, so one library serves every parameter value (one compilation per model, ever):
    prefer this to compiling problem Functions that carry parameter values as constants.
    """
    f, f_y, f_p = library_functions(model)
    y, p = model.symbols
    jacobian = ca.Function(f"{f.name()}_jacobian", [y, p], [f_y(y, p), f_p(y, p)], ["y", "p"], ["f_y", "f_p"])
    return Evaluator(compiled(f, order=0)), Evaluator(compiled(jacobian, order=0))


# --- the reusable library of a model ------------------------------------------------------
def library_functions(model: Model) -> list[ca.Function]:
    """``[f, f_y, f_p]`` of ``model`` as SX Functions of ``(y, p)`` with dense outputs, named
    ``NAME_casadi_f``, ``NAME_casadi_f_y``, ``NAME_casadi_f_p`` (``NAME`` = :func:`c_identifier`)."""
    y, p = model.symbols
    f = model.expression
    outputs = {"f": f, "f_y": ca.densify(ca.jacobian(f, y)), "f_p": ca.densify(ca.jacobian(f, p))}
    prefix = f"{c_identifier(model.name)}_casadi"
    return [ca.Function(f"{prefix}_{k}", [y, p], [v], ["y", "p"], [k]) for k, v in outputs.items()]


def write_library(model: Model, out_dir: str | Path) -> list[Path]:
    """Write the C library of ``model`` to ``out_dir`` (created); return the files written.

    ``NAME.h`` documents the API (state order, parameter order with datum values and units) and
    ``NAME.c`` implements it over ``NAME_casadi.c`` (CasADi's code of ``f``, ``f_y``, ``f_p``);
    ``example.c`` evaluates the model at the datum and prints with ``%.17g``; the ``Makefile``'s
    default target builds ``libNAME.so`` and ``example``, so ``make -C out_dir`` is all it takes.
    ``README.md`` shows the calls from C, Python (ctypes) and CasADi. No machine paths are written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = c_identifier(model.name)
    functions = library_functions(model)
    generator = ca.CodeGenerator(f"{name}_casadi", {"with_header": True})
    for f in functions:
        generator.add(f)
    generator.generate(f"{out}{os.sep}")
    size = {k: max(max(getattr(f, k)() for f in functions), 1) for k in ("sz_arg", "sz_res", "sz_iw", "sz_w")}
    values = {
        "name": name,
        "NAME": name.upper(),
        "model": model.name,
        "description": (model.description or "an autonomous ODE").replace("*/", "* /"),
        "n": str(model.n_states),
        "np": str(len(model.params)),
        "states": _table([(s, model.units.get(s, "")) for s in model.states]),
        "params": _table([(k, f"{v!r:<24} {model.units.get(k, '')}") for k, v in model.params.items()]),
        "state_names": ", ".join(f'"{s}"' for s in model.states),
        "param_names": ", ".join(f'"{k}"' for k in model.params),
        "datum": ", ".join(repr(v) for v in model.params.values()),
        **{k.upper(): str(v) for k, v in size.items()},
    }
    files = {f"{name}.h": _HEADER, f"{name}.c": _SOURCE, "example.c": _EXAMPLE, "Makefile": _MAKEFILE}
    files["README.md"] = _README
    for file_name, template in files.items():
        (out / file_name).write_text(_fill(template, values))
    return [out / f"{name}_casadi.c", out / f"{name}_casadi.h", *(out / k for k in files)]


def command(model_name: str, out_dir: str | Path) -> str:
    """``flutter-track codegen MODEL -o DIR``: write the library; return what to print.

    Raises :class:`~flutter_casadi.model.ode.ModelError` for an unknown or a piecewise-smooth model
    (a one-line CLI error).
    """
    from ..model.library import smooth_model

    model = smooth_model(model_name, "codegen")
    files = write_library(model, out_dir)
    name = c_identifier(model.name)
    listing = "\n".join(f"  {f.name}" for f in files)
    return (
        f"C library of model {model.name!r} ({model.n_states} states, {len(model.params)} parameters) "
        f"in {out_dir}:\n{listing}\nbuild: make -C {out_dir}   (lib{name}.so and ./example; see README.md)"
    )


def _table(rows: list[tuple[str, str]]) -> str:
    return "\n".join(f" *     [{i:2d}] {a:<14} {b}".rstrip() for i, (a, b) in enumerate(rows))


def _fill(template: str, values: dict[str, str]) -> str:
    """``template`` with every ``@key@`` replaced by ``values[key]``."""
    return re.sub(r"@(\w+)@", lambda m: values[m.group(1)], template)


_HEADER = """\
/* @name@.h: C library of the flutter-casadi model '@model@':
 * @description@.
 *
 * The model is the autonomous ODE  y' = f(y, p)  with
 *   states y, in this order (@n@):
@states@
 *   parameters p, in this order (@np@), datum value and units:
@params@
 *
 * Every function returns 0 on success; arrays are caller-allocated doubles; the functions are
 * reentrant and thread-safe (their work arrays live on the stack):
 *   @name@_f  (y, p, dydt)  dydt[i] = f_i(y, p)                                   (n)
 *   @name@_f_y(y, p, f_y)   f_y[i + n j] = d f_i / d y_j, column-major              (n x n)
 *   @name@_f_p(y, p, f_p)   f_p[i + n k] = d f_i / d p_k, column-major              (n x np)
 * @name@_datum holds the datum parameter vector. The same three functions in CasADi's calling
 * convention (for casadi.external) are @name@_casadi_f, @name@_casadi_f_y, @name@_casadi_f_p.
 */
#ifndef @NAME@_H
#define @NAME@_H
#ifdef __cplusplus
extern "C" {
#endif

#define @NAME@_N_STATES @n@
#define @NAME@_N_PARAMS @np@

extern const char *const @name@_state_names[@NAME@_N_STATES];
extern const char *const @name@_param_names[@NAME@_N_PARAMS];
extern const double @name@_datum[@NAME@_N_PARAMS];

int @name@_f(const double *y, const double *p, double *dydt);
int @name@_f_y(const double *y, const double *p, double *f_y);
int @name@_f_p(const double *y, const double *p, double *f_p);

#ifdef __cplusplus
}
#endif
#endif
"""

_SOURCE = """\
/* @name@.c: the API of @name@.h over CasADi's generated @name@_casadi.c. */
#include "@name@.h"
#include "@name@_casadi.h"

const char *const @name@_state_names[@NAME@_N_STATES] = {@state_names@};
const char *const @name@_param_names[@NAME@_N_PARAMS] = {@param_names@};
const double @name@_datum[@NAME@_N_PARAMS] = {@datum@};

typedef int (*casadi_function)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);

static int call(casadi_function fn, const double *y, const double *p, double *out) {
  const casadi_real *arg[@SZ_ARG@] = {y, p};
  casadi_real *res[@SZ_RES@] = {out};
  casadi_int iw[@SZ_IW@];
  casadi_real w[@SZ_W@];
  return fn(arg, res, iw, w, 0);
}

int @name@_f(const double *y, const double *p, double *dydt) { return call(@name@_casadi_f, y, p, dydt); }
int @name@_f_y(const double *y, const double *p, double *f_y) { return call(@name@_casadi_f_y, y, p, f_y); }
int @name@_f_p(const double *y, const double *p, double *f_p) { return call(@name@_casadi_f_p, y, p, f_p); }
"""

_EXAMPLE = """\
/* example.c: model '@model@' at the datum parameters and the state given on the command line
 * (default y[i] = 0.001 (i + 1)): prints y, f, f_y and f_p, one number a line, with %.17g.
 * Usage: ./example [y_0 ... y_{n-1}] */
#include <stdio.h>
#include <stdlib.h>
#include "@name@.h"

int main(int argc, char **argv) {
  enum { N = @NAME@_N_STATES, NP = @NAME@_N_PARAMS };
  static double y[N], f[N], f_y[N * N], f_p[N * NP];
  int i, j;
  if (argc != 1 && argc != N + 1) {
    fprintf(stderr, "usage: %s [y_0 ... y_%d]\\n", argv[0], N - 1);
    return 2;
  }
  for (i = 0; i < N; ++i) y[i] = argc > 1 ? strtod(argv[i + 1], NULL) : 0.001 * (i + 1);
  if (@name@_f(y, @name@_datum, f) || @name@_f_y(y, @name@_datum, f_y) || @name@_f_p(y, @name@_datum, f_p)) {
    fprintf(stderr, "evaluation failed\\n");
    return 1;
  }
  for (i = 0; i < N; ++i) printf("y[%d] = %.17g  # %s\\n", i, y[i], @name@_state_names[i]);
  for (i = 0; i < N; ++i) printf("f[%d] = %.17g\\n", i, f[i]);
  for (i = 0; i < N; ++i)
    for (j = 0; j < N; ++j) printf("f_y[%d][%d] = %.17g\\n", i, j, f_y[i + N * j]);
  for (i = 0; i < N; ++i)
    for (j = 0; j < NP; ++j)
      printf("f_p[%d][%d] = %.17g  # d/d %s\\n", i, j, f_p[i + N * j], @name@_param_names[j]);
  return 0;
}
"""

_MAKEFILE = """\
# The C library of the flutter-casadi model '@model@': `make` builds lib@name@.so and ./example.
# Override as usual, e.g. `make CC=clang CFLAGS=-O3`.
CFLAGS ?= -O2
NAME = @name@

all: lib$(NAME).so example

lib$(NAME).so: $(NAME).c $(NAME)_casadi.c $(NAME).h $(NAME)_casadi.h
\t$(CC) $(CFLAGS) -fPIC -shared -o $@ $(NAME).c $(NAME)_casadi.c -lm

example: example.c $(NAME).h lib$(NAME).so
\t$(CC) $(CFLAGS) -o $@ example.c -L. -l$(NAME) -Wl,-rpath,'$$ORIGIN' -lm

clean:
\trm -f lib$(NAME).so example

.PHONY: all clean
"""

_README = """\
# lib@name@: the model '@model@' in C

@description@: `y' = f(y, p)`, @n@ states, @np@ parameters (order, datum values and units in
`@name@.h`). `make` builds `lib@name@.so` and `./example`, which prints `f`, `f_y`, `f_p` at the
datum and `y[i] = 0.001 (i + 1)` (or the state given as its arguments).

C (link with `-L. -l@name@ -lm`):

```c
#include "@name@.h"
double y[@NAME@_N_STATES] = {0}, dydt[@NAME@_N_STATES], f_y[@NAME@_N_STATES * @NAME@_N_STATES];
@name@_f(y, @name@_datum, dydt);
@name@_f_y(y, @name@_datum, f_y); /* column-major: f_y[i + n j] = d f_i / d y_j */
```

Python (ctypes):

```python
import ctypes
import numpy as np

lib = ctypes.CDLL("./lib@name@.so")
ptr = ctypes.POINTER(ctypes.c_double)
lib.@name@_f.argtypes = [ptr, ptr, ptr]
p = np.array((ctypes.c_double * @np@).in_dll(lib, "@name@_datum"))
y, dydt = np.zeros(@n@), np.zeros(@n@)
lib.@name@_f(y.ctypes.data_as(ptr), p.ctypes.data_as(ptr), dydt.ctypes.data_as(ptr))
```

CasADi: `casadi.external("@name@_casadi_f", "./lib@name@.so")` (and `_f_y`, `_f_p`).
"""
