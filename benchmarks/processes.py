"""Whole-process timings of five commands as a user runs them, each in a fresh Python process: wall
time, CPU time (user + system, the process and its compilers, from ``os.wait4``), peak memory (the
process's ``VmHWM``; ``ru_maxrss`` would include the benchmark process it was forked from), the
accuracy of what they compute, and how many corrector calls fell back to IPOPT.

Besides, AUTO's demos ab at B = 17 and tor (tests/demos) with defaults, their accuracy the count of
published points reproduced within tolerance.

1. the AUTO demo 'ab' (``u1' = -u1 + p1 (1 - u1) exp(u2)``,
   ``u2' = -u2 + p1 p2 (1 - u1) exp(u2) - p3 u2``, ``p2 = 14``, ``p3 = 2``):
   ``flutter-track continue AB.py:ab --param p1 --range 0 0.2 --start 0,0 --periodic``;
2. figure 9's equilibria and LCO families from the command line: ``flutter-track continue basic-freeplay
   --set K_psi=0.3 --set K_theta=0.4 --param K_theta --range 0.04 0.5 --start 0.0019,0.0004,0,0
   --periodic --mark K_theta=0.15`` (defaults: meshes adapted to 1e-6);
3. ``flutter-track run problems/fig09.toml`` (the figure).

Accuracy: the period at K_theta = 0.15 and the fold of cycles (LPC) against the reference branch
``tests/data/basic-freeplay-lco-kpsi0.3.csv`` (1200 x 4 intervals; UZ period 0.3561623551, LPC
0.2804980401), the worst of the two mirrored families; for 'ab' the Hopf point and where the family
ends (no reference). Numbers are read from ``summary.json``, or from the printed table when the
command wrote none. The IPOPT count is ``flutter_casadi.core.continuation.corrector_calls``, read
at the end of the process (``n/a`` on code without it).

Where AUTO-07p is installed (:mod:`benchmarks.auto07p`), the fig. 9 command and the two demos are
also computed by AUTO-07p on the same vector field, and AUTO's row is their group's reference: ``x
ref`` is then this code's time over AUTO's in the same session (the targets: at most 0.5 for
figure 9, 5 for ab and 32 for tor, from the times AUTO took when they were set).

Each command runs in the code of this checkout (the reference row without AUTO), with
``FLUTTER_CASADI_CODEGEN=0`` (CasADi's VM), and in a baseline revision exported by ``git archive``
(``--baseline REV``, default ``main``), all in the same session, so that the ratios compare like
with like; the compiler cache is warmed first (no row pays a compilation).
``python -m benchmarks.processes [--baseline REV]`` prints the table alone.
"""

from __future__ import annotations

import argparse
import compileall
import csv
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks import auto07p
from benchmarks.auto07p import AutoRun
from benchmarks.timing import Row, progress

REPOSITORY = Path(__file__).resolve().parent.parent
REFERENCE = REPOSITORY / "tests" / "data" / "basic-freeplay-lco-kpsi0.3.csv"
CONVERGENCE = REPOSITORY / "results" / "deadband-convergence" / "convergence.json"
AB_MODEL = """\
import casadi as ca
from flutter_casadi import Model


def ab() -> Model:
    def rhs(y, p):
        u1, u2 = y[0], y[1]
        e = ca.exp(u2)
        return [-u1 + p["p1"] * (1 - u1) * e, -u2 + p["p1"] * p["p2"] * (1 - u1) * e - p["p3"] * u2]

    return Model(name="ab", states=["u1", "u2"], params={"p1": 0.0, "p2": 14.0, "p3": 2.0}, rhs=rhs)
"""
# the CLI in-process, the engine's corrector counts written at exit (the CLI may exit with an error)
# and the process's own peak memory (VmHWM: ru_maxrss would count the benchmark process it forked from)
WRAPPER = """\
import atexit, json, os, re, sys
from flutter_casadi.core import continuation
def _counts():
    status = open("/proc/self/status").read() if os.path.exists("/proc/self/status") else ""
    peak = re.search(r"VmHWM:\\s*(\\d+) kB", status)
    with open(os.environ["BENCHMARK_COUNTS"], "w") as f:
        json.dump({"calls": getattr(continuation, "corrector_calls", None),
                   "peak": int(peak.group(1)) * 1024 if peak else None}, f)
atexit.register(_counts)
from flutter_casadi.cli import main
sys.exit(main(sys.argv[1:]))
"""


@dataclass
class Command:
    label: str
    argv: list[str]  # after ``flutter-track``; {ab}, {demos} (tests/demos/models) and {out} filled in
    demo: str | None = None  # the problem of tests/demos/reference.toml whose points it computes
    vm: bool = True  # also timed on CasADi's VM (off where that run alone takes many minutes)
    auto: AutoRun | None = None  # the same branches computed by AUTO-07p (benchmarks/auto07p.py)


# AUTO-07p's jobs. The demos' are their own c-files and commands (auto-07p/auto-07p demos/ab/c.ab.2
# and c.ab.3 at p2 = 17; demos/tor/c.tor and tor.auto's first three runs). Figure 9's: equilibria
# from K_theta = 0.4 down to 0.04, the family from the first Hopf point met (HB2) at NTST 1200 x 4
# with Floquet multipliers, a user point at 0.15, stopped where its period reaches 0.4312 (HB1's is
# 0.43128, reached along the family's vertical end); tolerances 1e-9 (at AUTO's default 1e-7 the
# period at 0.15 is 5.8e-7 off, in 7.7 s). From the nearly vertical Hopf point AUTO's family returns
# once to it (labelled LPC, BPC there) and leaves again, about 200 points. tor: with this AUTO (0.9.2,
# Debian) the third run, the family from the branch point of cycles, stops after 7 points on no
# convergence (MX), where the demo's published run reaches its NMX of 90.
_AB_EQUILIBRIA = dict(IPS=1, ILP=1, NTST=50, NCOL=4, IAD=3, ISP=1, ISW=1, NMX=400, NPR=400, RL0=0.0, RL1=0.25,
                      JAC=0, EPSL=1e-7, EPSU=1e-7, EPSS=1e-5, DS=0.01, DSMIN=0.001, DSMAX=0.05)  # fmt: skip
_TOR = dict(IPS=1, ILP=1, NTST=25, NCOL=4, IAD=3, ISP=2, ISW=1, NMX=125, NPR=500, JAC=1, EPSL=1e-7, EPSU=1e-7,
            EPSS=1e-5, DS=0.001, DSMIN=0.0001, DSMAX=0.01, UZSTOP={1: [-0.9, -0.4]})  # fmt: skip
_FIG9 = dict(IPS=1, ILP=1, NTST=1200, NCOL=4, IAD=3, ISP=1, ISW=1, NMX=300, NPR=1000, JAC=1, EPSL=1e-7,
             EPSU=1e-7, EPSS=1e-5, DS=-0.001, DSMIN=1e-5, DSMAX=0.01, RL0=0.04, RL1=0.5)  # fmt: skip
AUTO_RUNS = {
    "ab": AutoRun(
        "{demos}/ab.py:ab",
        "p1",
        (0.0, 0.0),
        _AB_EQUILIBRIA,
        (
            "for hb in eq('HB'):\n"
            "    everything = everything + run(hb, IPS=2, ICP=[1, 11], NMX=500, RL1=0.5, DSMAX=0.5,\n"
            "                                  UZSTOP={11: 1000.0})\n"
        ),
        {"p2": 17.0},
    ),  # fmt: skip
    "tor": AutoRun(
        "{demos}/tor.py:tor",
        "rn",
        (0.0, 0.0, 0.0),
        _TOR,
        (
            "r2 = run(eq('HB1'), IPS=2, ICP=[1, 11])\n"
            "everything = everything + r2 + run(r2('BP1'), ISW=-1, NMX=90)\n"
        ),
    ),  # fmt: skip
    "fig9": AutoRun(
        "basic-freeplay",
        "K_theta",
        (0.0019, 0.0004, 0.0, 0.0),
        _FIG9,
        (
            "everything = everything + run(eq('HB')[0], IPS=2, ICP=[1, 11], ISP=2, NMX=1000, DS=0.0005,\n"
            "    DSMAX=0.02, EPSL=1e-9, EPSU=1e-9, EPSS=1e-6, UZR={1: 0.15}, UZSTOP={11: 0.4312})\n"
        ),
        {"K_psi": 0.3, "K_theta": 0.4},
    ),  # fmt: skip
}


COMMANDS = [
    Command(
        "ab demo, equilibria and periodic orbits, defaults",
        ["continue", "{ab}:ab", "--param", "p1", "--range", "0", "0.2", "--start", "0,0", "--periodic"],
    ),
    Command(
        "figure 9 from the CLI (continue basic-freeplay --periodic), defaults",
        [
            "continue",
            "basic-freeplay",
            "--set",
            "K_psi=0.3",
            "--set",
            "K_theta=0.4",
            "--param",
            "K_theta",
            "--range",
            "0.04",
            "0.5",
            "--start",
            "0.0019,0.0004,0,0",
            "--periodic",
            "--mark",
            "K_theta=0.15",
        ],
        auto=AUTO_RUNS["fig9"],
    ),  # fmt: skip
    Command("figure 9 problem file (run problems/fig09.toml)", ["run", "problems/fig09.toml"]),
    # on CasADi's VM (no compiler: kernels and Floquet multipliers interpreted) this run was stopped
    # after 12 minutes of CPU, against about half a minute in generated C; it is not repeated
    Command("figure 12 problem file (run problems/fig12.toml)", ["run", "problems/fig12.toml"], vm=False),
    Command(
        "AUTO demo ab at B = 17 (tests/demos), defaults",
        [
            "continue",
            "{demos}/ab.py:ab",
            "--set",
            "p2=17",
            "--param",
            "p1",
            "--range",
            "0",
            "0.25",
            "--start",
            "0,0",
            "--periodic",
        ],
        "ab_p2_17",
        auto=AUTO_RUNS["ab"],
    ),  # fmt: skip
    Command(
        "AUTO demo tor (tests/demos), defaults",
        [
            "continue",
            "{demos}/tor.py:tor",
            "--param",
            "rn",
            "--range",
            "-0.9",
            "-0.4",
            "--start",
            "0,0,0",
            "--periodic",
        ],
        "tor",
        auto=AUTO_RUNS["tor"],
    ),  # fmt: skip
]


def reference_values() -> dict[str, float]:
    """The UZ period and the LPC of the reference LCO branch."""
    rows = list(
        csv.DictReader(line for line in REFERENCE.read_text().splitlines() if not line.startswith("#"))
    )
    uz = next(r for r in rows if r["type"] == "UZ")
    lpc = next(r for r in rows if r["type"] == "LPC")
    return {"period": float(uz["period_s"]), "lpc": float(lpc["K_theta"])}


def converged_values() -> dict[str, float]:
    """The same two values of the smooth model at e/d = 1e-4 on meshes adapted to 1e-8: the true
    deadband's plus the smooth-minus-true difference of the convergence study (results/
    deadband-convergence/convergence.json, from independent event-located simulations and hybrid
    orbits)."""
    data = json.loads(CONVERGENCE.read_text())
    i = data["ratios"].index(1e-4)
    keys = {"period": "period", "lpc": "LPC"}
    return {k: data["deadband"][key] + data["differences"][key][i] for k, key in keys.items()}


def _specials(out: Path, stdout: str) -> list[dict]:
    """``[{type, param, period}]`` of the periodic branches' special points (summary.json or the table)."""
    summary = out / "summary.json"
    found = []
    if summary.exists():
        data = json.loads(summary.read_text())
        for b in data.get("branches", []):
            for s in b.get("special_points", []):
                kind = b.get("kind")
                found.append({"type": s["type"], "kind": kind, "params": s.get("params", {}),
                              "period": s.get("period")})  # fmt: skip
        return found
    for line in stdout.splitlines():  # " 2  27   UZ          0.15  ...  T=0.35615775  yes"
        m = re.match(r"\s*\d+\s+\d+\s+([A-Z]+)\s+(\S+)\s.*?(T|omega)=(\S+)", line)
        if m:
            kind = "periodic" if m.group(3) == "T" else "equilibrium"
            period = float(m.group(4)) if kind == "periodic" else None
            found.append(
                {"type": m.group(1), "kind": kind, "params": {"_first": float(m.group(2))}, "period": period}
            )
    return found


def _demo_accuracy(demo: str, out: Path) -> str:
    """How many of the demo's published points the run reproduces within their tolerances."""
    sys.path.insert(0, str(REPOSITORY / "tests"))
    from demos import compare

    problem = tomllib.loads((REPOSITORY / "tests" / "demos" / "reference.toml").read_text())[demo]
    if not out.is_dir():
        return "no output"
    out.rename(out.parent / f"{demo}__default")
    results = [
        compare.best_over_runs(out.parent, demo, problem, pt, diagnostic=False) for pt in problem["points"]
    ]
    passed = sum(bool(r and r.get("found") and r.get("ok")) for r in results)
    return f"{passed} of {len(results)} published points within their tolerances (tests/demos/reference.toml)"


# figure 12's folds of cycles located at mesh_tol 1e-8 (results/fig12/refinement.md): the two Hopf
# family folds and the bowtie's five
FIG12_FOLDS = (
    0.3362390814, 0.3119561734, 0.6182423429, 0.3271971962, 0.4099648317, 0.3830423622, 0.3841272411,
)  # fmt: skip


def _accuracy(command: Command, specials: list[dict]) -> str:
    periodic = [s for s in specials if s["kind"] == "periodic"]
    if command.argv[-1].endswith("fig12.toml"):
        lpcs = np.array([s["params"]["K_theta"] for s in periodic if s["type"] == "LPC"])
        if not lpcs.size:
            return "no LPC found"
        error = max(float(np.min(np.abs(lpcs - v))) for v in FIG12_FOLDS)
        return f"folds to {error:.1e} in K_theta (vs the same located at mesh_tol 1e-8)"
    if command.argv[1].endswith(":ab"):
        hb = [s["params"].get("p1", s["params"].get("_first")) for s in specials if s["type"] == "HB"]
        hom = [s["params"].get("p1", s["params"].get("_first")) for s in periodic if s["type"] == "HOM"]
        return f"HB p1 {', '.join(f'{v:.10g}' for v in hb)}; HOM p1 {', '.join(f'{v:.10g}' for v in hom)}"
    ref = reference_values()
    periods = [s["period"] for s in periodic if s["type"] == "UZ" and s["period"]]
    lpcs = [s["params"].get("K_theta", s["params"].get("_first")) for s in periodic if s["type"] == "LPC"]
    if not periods or not lpcs:
        return "no UZ or LPC found"
    errors = []
    for values, source in ((ref, "tests/data's 1200 x 4 branch"), (converged_values(), "the 1e-8 meshes")):
        period_error = max(abs(p / values["period"] - 1) for p in periods)
        lpc_error = max(abs(v / values["lpc"] - 1) for v in lpcs)
        errors.append(f"period at 0.15 to {period_error:.1e}, LPC to {lpc_error:.1e} (vs {source})")
    return "; ".join(errors)


def run_command(tree: Path, command: Command, env: dict[str, str] | None = None) -> dict:
    """One command in a fresh process on the code of ``tree``: times, memory, accuracy, IPOPT calls."""
    with tempfile.TemporaryDirectory() as tmp:
        ab = Path(tmp) / "ab.py"
        ab.write_text(AB_MODEL)
        out, counts = Path(tmp) / "out", Path(tmp) / "counts.json"
        demos = REPOSITORY / "tests" / "demos" / "models"
        argv = [a.format(ab=ab, demos=demos) for a in command.argv] + ["-o", str(out)]
        environment = {**os.environ, **(env or {}), "PYTHONPATH": str(tree), "BENCHMARK_COUNTS": str(counts)}
        environment.pop("FLUTTER_TRACK_DEBUG", None)
        logs = [Path(tmp) / name for name in ("stdout", "stderr")]
        with logs[0].open("w") as stdout, logs[1].open("w") as stderr:
            start = time.perf_counter()
            process = subprocess.Popen([sys.executable, "-c", WRAPPER, *argv], cwd=tree, env=environment,
                                       stdout=stdout, stderr=stderr)  # fmt: skip
            _, status, usage = os.wait4(process.pid, 0)  # this child's own resource usage
            wall = time.perf_counter() - start
        process.returncode = os.waitstatus_to_exitcode(status)
        report = json.loads(counts.read_text()) if counts.exists() else {}
        calls = report.get("calls")
        specials = _specials(out, logs[0].read_text())
        errors = logs[1].read_text().strip().splitlines()
        accuracy = _demo_accuracy(command.demo, out) if command.demo else _accuracy(command, specials)
    return {
        "wall": wall,
        "cpu": usage.ru_utime + usage.ru_stime,
        "memory": report.get("peak") or usage.ru_maxrss * 1024,  # ru_maxrss: kB on Linux, an upper bound
        "code": process.returncode,
        "accuracy": accuracy,
        "ipopt": "n/a" if not calls else str(calls.get("ipopt", "n/a")),
        "stderr": errors[-1:] if process.returncode else [],
    }


def export(revision: str) -> Path | None:
    """The source tree of ``revision`` in a temporary directory (``git archive``), or None."""
    check = subprocess.run(["git", "-C", str(REPOSITORY), "rev-parse", "--verify", "--quiet", revision],
                           capture_output=True, text=True)  # fmt: skip
    if check.returncode != 0:
        return None
    directory = Path(tempfile.mkdtemp(prefix="benchmark-baseline-"))
    archive = subprocess.run(
        ["git", "-C", str(REPOSITORY), "archive", revision], capture_output=True, check=True
    )
    subprocess.run(["tar", "-x", "-C", str(directory)], input=archive.stdout, check=True)
    return directory


def _note(result: dict, reference: bool) -> str:
    parts = [f"CPU {result['cpu']:.3g} s", f"peak {result['memory'] / 2**20:.0f} MiB", result["accuracy"],
             f"IPOPT fallbacks {result['ipopt']}"]  # fmt: skip
    if result["code"]:
        parts.append(f"exit {result['code']}: {' '.join(result['stderr'])[:120]}")
    return "; ".join(parts) + ("; reference" if reference else "")


def run(baseline: str | None = "main", repeats: int = 1, vm: bool = True) -> list[Row]:
    """One row per command and variant: the best wall time of ``repeats`` runs (``vm``: also with
    CasADi's VM; ``baseline``: also on that revision)."""
    variants: list[tuple[str, Path, dict]] = [("this code, generated C", REPOSITORY, {})]
    if vm:
        variants.append(("this code, CasADi VM", REPOSITORY, {"FLUTTER_CASADI_CODEGEN": "0"}))
    tree = export(baseline) if baseline else None
    if tree is not None:
        commit = subprocess.run(["git", "-C", str(REPOSITORY), "rev-parse", "--short", baseline],
                                capture_output=True, text=True).stdout.strip()  # fmt: skip
        variants.append((f"baseline {baseline} ({commit}), generated C", tree, {}))
    for label, where, env in variants:  # warm the compiler cache of every tree: no row compiles
        progress(f"processes: warming the compiler cache ({label})")
        # bytecode as an installed package has it (pip compiles it): with PYTHONDONTWRITEBYTECODE set,
        # every process would otherwise compile the package's sources again, 0.2 s each
        compileall.compile_dir(where / "flutter_casadi", quiet=1)
        run_command(where, COMMANDS[0], env)
    rows = []
    for command in COMMANDS:
        for label, where, env in variants:
            if env and not command.vm:
                continue
            best = None
            for r in range(repeats):
                progress(f"processes: {command.label} / {label}, run {r + 1} of {repeats}")
                result = run_command(where, command, env)
                if best is None or result["wall"] < best["wall"]:
                    best = result
            reference = where is REPOSITORY and not env and not (command.auto and auto07p.available())
            rows.append(Row(command.label, label, best["wall"], "run", _note(best, reference)))
        if command.auto and auto07p.available():
            progress(f"processes: {command.label} / AUTO-07p")
            rows.append(_auto_row(command))
    return rows


def _auto_row(command: Command) -> Row:
    """AUTO-07p's run of ``command``'s branches: the reference row of its group."""
    result = auto07p.timed(command.auto, REPOSITORY / "tests" / "demos" / "models")
    specials = result["specials"]
    found = auto07p.summary(result)
    result["accuracy"] = found if command.demo else f"{found}; {_accuracy(command, _closest(specials))}"
    note = _note(result, True).replace("; IPOPT fallbacks n/a", "")
    return Row(command.label, f"AUTO-07p {auto07p.version()}", result["wall"], "run", note)


def _closest(specials: list[dict]) -> list[dict]:
    """Of an AUTO run of figure 9, the user point at K_theta = 0.15 and the fold of cycles nearest the
    reference's (AUTO also labels the start at the nearly vertical Hopf point, and the fold each time
    the family passes it: see ``AUTO_RUNS``)."""
    periodic = [s for s in specials if s["kind"] == "periodic"]
    uz = [s for s in periodic if s["type"] == "UZ" and abs(s["params"]["K_theta"] - 0.15) < 1e-6]
    lpc = [s for s in periodic if s["type"] == "LPC"]
    nearest = min(lpc, key=lambda s: abs(s["params"]["K_theta"] - reference_values()["lpc"]), default=None)
    return uz + ([nearest] if nearest else [])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.processes", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--baseline", default="main", help="revision to compare with ('none': no baseline)")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--write", type=Path, help="also write the table, the command and the machine here")
    args = parser.parse_args(argv)
    from benchmarks.__main__ import machine, table

    info = machine()
    rows = run(None if args.baseline == "none" else args.baseline, args.repeats)
    lines = table(rows)
    print("\n".join(lines))
    if args.write:
        command = f"python -m benchmarks.processes --baseline {args.baseline} --write {args.write}"
        about = "\n".join(f"- {k}: {v}" for k, v in info.items())
        args.write.write_text(
            f"# Whole processes against AUTO-07p\n\nWritten by `{command}` on {time.strftime('%Y-%m-%d')} "
            f"(see `benchmarks/processes.py` and `benchmarks/auto07p.py`; results/benchmarks.md explains the "
            f"columns).\n\nMachine:\n{about}\n\n" + "\n".join(lines) + "\n"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
