"""AUTO-07p on the same branches, timed as a whole process in the same session as this code's runs.

AUTO-07p is the Debian package ``auto-07p`` (with ``gfortran``, which its command language uses to
link an equations file): ``apt-get install auto-07p gfortran``. Without them the rows are skipped.

The equations file is C whose right-hand side and Jacobians ``f``, ``f_u``, ``f_p`` are CasADi's
generated code of the same :class:`~flutter_casadi.model.ode.Model` this code continues, so both
tools evaluate the same vector field; ``JAC`` says whether AUTO uses those Jacobians or its own
differences. The continued parameter is AUTO's ``PAR(1)``, the others ``PAR(12)`` onwards (``PAR(11)``
is AUTO's period). A run is AUTO's command language on a script: the equilibria from ``start``
(corrected first by Newton on the model, as AUTO wants a solution to start from), then the periodic
families as :class:`AutoRun` says. The special points are read from the saved bifurcation file
(``b.<name>``), 11 digits, in the form :mod:`benchmarks.processes` compares with its references.
Each run is made once to compile the equations, then timed (wall, CPU of the process tree, peak
memory of the largest process) on one OpenMP thread (the package builds the equations with OpenMP;
this code runs on one core).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.optimize import fsolve

from flutter_casadi.model.library import load_model
from flutter_casadi.model.ode import Model

PERIOD_INDEX = 11  # AUTO's PAR(11), the period of a periodic solution
FIRST_OTHER = 12  # where the parameters other than the continued one are put
# AUTO's type numbers (the TY column) as the names this code's summaries use
TYPES = {1: "BP", 2: "LP", 3: "HB", 4: "UZ", -4: "UZ", 5: "LPC", 6: "BPC", 7: "PD", 8: "NS", 9: "EP",
         -9: "MX"}  # fmt: skip
PERIODIC_NAMES = {"LP": "LPC", "BP": "BPC"}


def available() -> bool:
    """Whether AUTO-07p's command language and a Fortran compiler are installed."""
    return shutil.which("auto-07p") is not None and shutil.which("gfortran") is not None


def version() -> str:
    """The installed package's version (``dpkg``), or ``?``."""
    query = ["dpkg-query", "-W", "-f", "${Version}", "auto-07p"]
    query = subprocess.run(query, capture_output=True, text=True)
    return query.stdout.strip() or "?"


@dataclass(frozen=True)
class AutoRun:
    """An AUTO-07p job on a model: ``constants`` are the equilibrium run's c-file keywords (``NDIM``,
    ``NPAR``, ``ICP`` added), ``script`` the command-language lines after ``eq = run(e=..., c=...)``
    that compute the periodic families and collect every run in ``everything``."""

    model: str
    free: str
    start: tuple[float, ...]
    constants: dict[str, object]
    script: str
    params: dict[str, float] = field(default_factory=dict)


def equations(model: Model, free: str, values: dict[str, float], start: np.ndarray) -> str:
    """AUTO's C equations file for ``model``: ``func`` from CasADi's generated C, ``stpnt`` the start."""
    y, p = model.symbols
    f = model.expression
    function = ca.Function(
        "model_f", [y, p], [f, ca.densify(ca.jacobian(f, y)), ca.densify(ca.jacobian(f, p))]
    )
    generator = ca.CodeGenerator("model_f", {"with_header": False})
    generator.add(function)
    names = model.param_names
    where = _slots(names, free)
    datum = model.parameter_vector(values)
    n, m = model.n_states, len(names)
    lines = [
        '#include "auto_f2c.h"',
        generator.dump(),
        f"static const int SLOT[{m}] = {{{', '.join(map(str, where))}}};",
        f"static const double DATUM[{m}] = {{{', '.join(repr(float(v)) for v in datum)}}};",
        f"static const double START[{n}] = {{{', '.join(repr(float(v)) for v in start)}}};",
        "static int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,",
        "         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp) {",
        f"  double p[{m}], fu[{n * n}], fp[{n * m}];",
        f"  casadi_int iw[{function.sz_iw() + 1}]; double w[{function.sz_w() + 1}];",
        f"  for (int k = 0; k < {m}; k++) p[k] = par[SLOT[k]];",
        "  const double *arg[2] = {u, p};",
        "  double *res[3] = {f, ijac ? fu : 0, ijac > 1 ? fp : 0};",
        "  model_f(arg, res, iw, w, 0);",
        f"  if (ijac) for (int k = 0; k < {n * n}; k++) dfdu[k] = fu[k];",
        f"  if (ijac > 1) for (int k = 0; k < {m}; k++) for (int i = 0; i < {n}; i++)",
        f"    dfdp[i + SLOT[k] * ndim] = fp[i + k * {n}];",
        "  return 0;",
        "}",
        "static int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par) {",
        f"  for (int k = 0; k < {m}; k++) par[SLOT[k]] = DATUM[k];",
        f"  for (int i = 0; i < {n}; i++) u[i] = START[i];",
        "  return 0;",
        "}",
        "static int bcnd() { return 0; }",
        "static int icnd() { return 0; }",
        "static int fopt() { return 0; }",
        "static int pvls() { return 0; }",
    ]
    return "\n".join(lines) + "\n"


def _slots(names: tuple[str, ...], free: str) -> list[int]:
    """AUTO's PAR index (0-based) of each model parameter: ``free`` at 0, the others from PAR(12)."""
    slots, next_slot = [], FIRST_OTHER - 1
    for name in names:
        if name == free:
            slots.append(0)
        else:
            slots.append(next_slot)
            next_slot += 1
    return slots


def _constants(run: AutoRun, model: Model) -> str:
    keys = {"NDIM": model.n_states, "NPAR": FIRST_OTHER + len(model.param_names) - 2, "ICP": [1],
            **run.constants}  # fmt: skip
    return "\n".join(f"{k} = {v!r}" for k, v in keys.items()) + "\n"


def _equilibrium(model: Model, values: dict[str, float], guess: tuple[float, ...]) -> np.ndarray:
    p = model.parameter_vector(values)
    y, _, ok, message = fsolve(lambda y: model(y, p), np.asarray(guess, float), full_output=True, xtol=1e-14)
    if ok != 1:
        raise RuntimeError(f"no equilibrium near the AUTO start: {message}")
    return y


def special_points(path: Path, free: str) -> list[dict]:
    """``[{type, kind, params, period}]`` of the labelled points of an AUTO bifurcation file."""
    found, columns = [], []
    for line in path.read_text().splitlines():
        fields = line.split()
        if not fields:
            continue
        if fields[0] == "0":
            if "PT" in fields:
                columns = line.split()[1:]
            continue
        branch, point, kind, label = (int(v) for v in fields[:4])
        if label == 0 or kind == 0:
            continue
        values = [float(v.replace("D", "E")) for v in fields[4:]]
        periodic = "PERIOD" in " ".join(columns)
        name = TYPES.get(kind, str(kind))
        if periodic:
            name = PERIODIC_NAMES.get(name, name)
        found.append({"type": name, "kind": "periodic" if periodic else "equilibrium",
                      "params": {free: values[0]}, "period": values[-1] if periodic else None,
                      "branch": branch, "point": abs(point)})  # fmt: skip
    return found


def prepare(run: AutoRun, directory: Path, demos: Path) -> None:
    """The equations, constants and script of ``run`` in ``directory``, compiled by a first run."""
    model = load_model(run.model.format(demos=demos))
    start = _equilibrium(model, run.params, run.start)
    (directory / "model.c").write_text(equations(model, run.free, run.params, start))
    (directory / "c.model").write_text(_constants(run, model))
    script = "eq = run(e='model', c='model')\neverything = eq\n" + run.script
    (directory / "job.auto").write_text(script + "\nsave(everything, 'out')\n")
    _auto(directory)


def _auto(directory: Path) -> tuple[float, os.struct_rusage]:
    start = time.perf_counter()
    with (directory / "log").open("w") as log:
        env = {**os.environ, "OMP_NUM_THREADS": "1"}  # one thread, as this code runs
        process = subprocess.Popen(["auto-07p", "job.auto"], cwd=directory, stdout=log, stderr=log, env=env)
        _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0 or not (directory / "b.out").exists():
        tail = (directory / "log").read_text().strip().splitlines()[-1:]
        raise RuntimeError(f"AUTO-07p failed: {' '.join(tail)[:160]}")
    return wall, usage


def timed(run: AutoRun, demos: Path) -> dict:
    """``run`` prepared and timed once: wall and CPU seconds, peak memory and its special points."""
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        prepare(run, directory, demos)
        (directory / "b.out").unlink()
        wall, usage = _auto(directory)
        points = special_points(directory / "b.out", run.free)
        count = sum(1 for line in (directory / "b.out").read_text().splitlines() if line.split()[:1] != ["0"])
    return {"wall": wall, "cpu": usage.ru_utime + usage.ru_stime, "memory": usage.ru_maxrss * 1024,
            "specials": points, "points": count, "code": 0, "ipopt": "n/a", "stderr": []}  # fmt: skip


def summary(result: dict) -> str:
    """The points of an AUTO run and its special points counted by type (MX: no convergence)."""
    counts: dict[str, int] = {}
    for p in result["specials"]:
        if p["type"] not in ("EP", "UZ"):
            counts[p["type"]] = counts.get(p["type"], 0) + 1
    return f"{result['points']} points; " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))


if __name__ == "__main__":  # ``python -m benchmarks.auto07p``: only whether AUTO is there
    missing = "AUTO-07p not installed (apt-get install auto-07p gfortran)"
    print(f"AUTO-07p {version()} available" if available() else missing)
    sys.exit(0 if available() else 1)
