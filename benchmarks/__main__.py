"""``python -m benchmarks [--quick] [--baseline REV] [--write results/benchmarks.md]``: run every
suite, print the table, optionally write it (with the command and the machine) as Markdown. On a
terminal, progress (which suite, which run) goes to stderr; otherwise only the table is printed."""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import time
from pathlib import Path

import casadi as ca
import numpy as np
import scipy

from benchmarks import compile_cost, evaluation, lco_branch, newton_step, processes, simulation, studies
from benchmarks.timing import Row, progress


def machine() -> dict[str, str]:
    """nproc, the CPU model, the compiler and the library versions."""
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor())  # fmt: skip
    cc = shutil.which("cc")
    compiler = (
        subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
        if cc
        else "none"
    )
    repo = Path(__file__).resolve().parent.parent
    git = ["git", "-C", str(repo)]
    commit = subprocess.run(
        [*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    dirty = subprocess.run(  # results/ does not count: a run writes its tables there
        [*git, "status", "--porcelain", "--untracked-files=no", "--", ".", ":!results"],
        capture_output=True,
        text=True,
    )
    changed = len(dirty.stdout.splitlines())
    return {
        "code": f"commit {commit}" + (f" with uncommitted changes in {changed} files" if changed else ""),
        "load average at start": " ".join(f"{x:.2f}" for x in os.getloadavg()),
        "nproc": str(os.cpu_count()),
        "CPU": cpu,
        "C compiler": compiler,
        "Python": platform.python_version(),
        "versions": f"casadi {ca.__version__}, numpy {np.__version__}, scipy {scipy.__version__}",
    }


def _format_time(seconds: float) -> str:
    for scale, unit in ((1, "s"), (1e-3, "ms"), (1e-6, "us"), (1e-9, "ns")):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds:.3g} s"


def table(rows: list[Row]) -> list[str]:
    """Markdown table lines; ``x ref`` is the time over its group's row whose note is, or ends with,
    ``reference``."""
    lines = ["| benchmark | variant | time | x ref | note |", "| --- | --- | ---: | ---: | --- |"]
    reference = {r.group: r.seconds for r in rows if r.note == "reference" or r.note.endswith("; reference")}
    for r in rows:
        ratio = f"{r.seconds / reference[r.group]:.3g}" if r.group in reference else ""
        lines.append(
            f"| {r.group} | {r.variant} | {_format_time(r.seconds)} / {r.unit} | {ratio} | {r.note} |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument(
        "--quick",
        action="store_true",
        help="shorter timing budgets (noisier); whole processes without VM or baseline",
    )
    parser.add_argument("--write", type=Path, help="write the Markdown report here")
    parser.add_argument(
        "--baseline", default="main", help="revision the whole-process rows also run on ('none': skip)"
    )
    args = parser.parse_args(argv)
    budget, repeats = (0.1, 1) if args.quick else (0.5, 5)
    start, info = time.perf_counter(), machine()
    baseline = None if args.baseline == "none" else args.baseline
    suites = [
        ("compile cost", compile_cost.run),
        ("evaluation", lambda: evaluation.run(budget)),
        ("Newton step", lambda: newton_step.run(budget)),
        ("studies", lambda: studies.run(repeats)),
        ("simulation", lambda: simulation.run(50.0 if args.quick else 200.0)),
        ("figure 9 LCO branch", lambda: lco_branch.run(*((100, ()) if args.quick else (300, (200, 400))))),
        ("whole processes", lambda: processes.run(None if args.quick else baseline, 1, vm=not args.quick)),
    ]
    rows = []
    for number, (name, suite) in enumerate(suites, 1):
        progress(f"[{number}/{len(suites)}] {name}")
        rows += suite()
    lines = table(rows)
    print("\n".join(lines))
    progress(f"{time.perf_counter() - start:.0f} s in all")
    if args.write:
        command = "python -m benchmarks" + (" --quick" if args.quick else "")
        command += (
            f" --baseline {args.baseline}" if args.baseline != "main" else ""
        ) + f" --write {args.write}"
        report = Path(__file__).with_name("report.md").read_text()
        info = "\n".join(f"- {k}: {v}" for k, v in info.items())
        args.write.write_text(report.format(command=command, machine=info, table="\n".join(lines),
                                            date=time.strftime("%Y-%m-%d")))  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
