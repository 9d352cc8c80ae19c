"""SIGINT and SIGTERM sent to a real ``flutter-track`` process at chosen moments: it stops within
about 2 s, with what was computed written (summary.json marked interrupted, the interrupted branch's
stop reason, its arrays, the figure of ``run``), one line on stderr and exit code 130 or 143; a
second signal exits at once; the workers of a study are gone with it.

The moment is chosen by a probe: the process runs ``main`` through a wrapper that replaces one
function of the package by one that appends a line to a marker file on entry (and its outcome on
exit) around the call (or around each call of the object it returns); the test waits for the marker,
then signals.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from support import MODELS, PROBLEMS, ROOT, continuation_problem, user_model

STOPPED_WITHIN = 2.5  # s from the signal to the process's end: the contract's 2 s, on a loaded machine
AT_ONCE = 0.5  # s: a second signal
WAIT = 120.0  # s: the longest wait for a marker (a cold start compiles generated C)

PROBE = """
import importlib, json, sys, time
from flutter_casadi.cli import main

def logged(real, marker, pause):
    calls = []

    def probed(*args, **kwargs):
        with open(marker, "a") as fh:
            fh.write(f"enter {time.monotonic()}\\n")
        outcome = "return"
        calls.append(None)
        try:
            if len(calls) == 1:
                time.sleep(pause)
            return real(*args, **kwargs)
        except BaseException as exc:
            outcome = type(exc).__name__
            raise
        finally:
            with open(marker, "a") as fh:
                fh.write(f"{outcome} {time.monotonic()}\\n")

    return probed

class Calls:  # the object a function returned, each call logged
    def __init__(self, inner, marker, pause):
        self._inner, self.__call__ = inner, logged(inner, marker, pause)

    def __call__(self, *args, **kwargs):
        return self.__dict__["__call__"](*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._inner, name)

def probe(module, function, marker, pause, returned):
    owner = importlib.import_module(module)
    real = getattr(owner, function)
    if returned:
        setattr(owner, function, lambda *args, **kwargs: Calls(real(*args, **kwargs), marker, pause))
    else:
        setattr(owner, function, logged(real, marker, pause))

for spec in json.loads(sys.argv[1]):
    probe(*spec)
sys.exit(main(sys.argv[2:]))
"""


@dataclass
class Probe:
    """``module:function``, replaced by a probe that writes to ``marker`` on entry and exit, sleeping
    ``pause`` seconds before its first call (a signal ends the sleep); with ``returned``, around each
    call of what it returns."""

    target: str
    marker: Path
    pause: float = 0.0
    returned: bool = False

    def spec(self) -> list:
        module, function = self.target.split(":")
        return [module, function, str(self.marker), self.pause, self.returned]

    def lines(self) -> list[tuple[str, float]]:
        """The ``(event, time)`` lines written so far: ``enter``, then ``return`` or an exception's type."""
        text = self.marker.read_text() if self.marker.exists() else ""
        complete = text[: text.rfind("\n") + 1]  # not a line still being written
        return [(e, float(t)) for e, t in (line.split() for line in complete.splitlines())]

    def entries(self) -> int:
        return sum(event == "enter" for event, _ in self.lines())


@dataclass
class Stopped:
    """A signalled process: its exit code, seconds from the first signal to its end, its output."""

    code: int
    elapsed: float
    out: str
    err: str


class Run:
    """``flutter-track ARGV`` in a subprocess (this checkout's code, stdout and stderr to files)."""

    def __init__(self, tmp_path: Path, argv: list, probes: tuple[Probe, ...] = (), env: dict | None = None):
        self.stdout, self.stderr = tmp_path / "stdout.txt", tmp_path / "stderr.txt"
        specs = json.dumps([p.spec() for p in probes])
        environment = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
        with open(self.stdout, "w") as out, open(self.stderr, "w") as err:
            self.process = subprocess.Popen(
                [sys.executable, "-c", PROBE, specs, *map(str, argv)],
                stdout=out, stderr=err, env=environment, cwd=tmp_path,
            )  # fmt: skip

    def signal(self, *signals: int, between: Probe | None = None) -> Stopped:
        """Send ``signals`` in turn (after the first, each once ``between`` was entered again) and wait
        for the end; ``elapsed`` runs from the last signal."""
        for k, signum in enumerate(signals):
            if k and between is not None:
                self.entered(between, k)
            sent = time.monotonic()
            self.process.send_signal(signum)
        try:
            code = self.process.wait(timeout=WAIT)
        except subprocess.TimeoutExpired:
            self.process.kill()
            raise
        elapsed = time.monotonic() - sent
        return Stopped(code, elapsed, self.stdout.read_text(), self.stderr.read_text())

    def wait_for(self, ready, what: str, poll: float = 0.01) -> None:
        """Poll ``ready()`` until true (the process still running)."""
        deadline = time.monotonic() + WAIT
        while not ready():
            assert self.process.poll() is None, f"ended before {what}: {self.stderr.read_text()}"
            assert time.monotonic() < deadline, f"no {what}"
            time.sleep(poll)

    def entered(self, probe: Probe, times: int = 1) -> None:
        """Wait until the probed function was entered ``times`` times."""
        self.wait_for(lambda: probe.entries() >= times, f"{probe.target} entered {times} times", 0.001)

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()


@pytest.fixture
def runs():
    """Start :class:`Run` objects; any left running at the end of the test is killed."""
    started: list[Run] = []

    def start(*args, **kwargs) -> Run:
        started.append(Run(*args, **kwargs))
        return started[-1]

    yield start
    for run in started:
        run.kill()


def assert_stopped(stop: Stopped, signum: int, kept: str) -> None:
    """Exit code 128 + signal within the bound; one stderr line ``flutter-track: interrupted; kept ...``."""
    assert stop.code == 128 + signum, stop.err
    assert stop.elapsed < STOPPED_WITHIN, f"{stop.elapsed:.2f} s"
    assert "Traceback" not in stop.err and "CasADi" not in stop.err
    assert stop.err.splitlines() == [f"flutter-track: interrupted; kept {kept}"], stop.err


def kept_branches(out: Path) -> tuple[dict, int]:
    """The summary of a stopped run and its points; each branch's arrays hold its points."""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True
    for b in summary["branches"]:
        with np.load(out / b["arrays"]) as arrays:
            assert arrays["arclength"].size == b["n_points"] >= 1
    return summary, sum(b["n_points"] for b in summary["branches"])


def reasons(branch: dict) -> list[str]:
    return [stop["reason"] for stop in branch["stop_reason"]]


def problem(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "problem.toml"
    path.write_text(textwrap.dedent(text))
    return path


def signalled_a_second_in(runs, tmp_path: Path, path: Path, out: Path, target: str, signum: int):
    """``run PATH -o OUT`` signalled a second after ``target`` (``module:function``) was entered: it
    stops within the bound with one line; the summary it kept and its points."""
    probe = Probe(target, tmp_path / "probe")
    run = runs(tmp_path, ["run", path, "-o", out], (probe,))
    run.entered(probe)
    time.sleep(1.0)
    stop = run.signal(signum)
    summary, n = kept_branches(out)
    assert_stopped(stop, signum, f"{n} points in {out}")
    return summary, n


LONG_STEPS = "settings = { ds = 1e-4, ds_max = 1e-4, max_steps = 20000 }"  # a branch lasting many seconds
LONG_FOLD = continuation_problem(user_model("fold"), "long", "mu", (-1.0, 2.0), "start = [1.0]", LONG_STEPS)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_during_an_equilibrium_branch_keeps_its_points(runs, tmp_path, signum):
    """``run`` of a 30000-step branch, signalled a second into it: the branch ends there, interrupted
    (the second half never began), and summary, arrays, figure and summary.md are written."""
    out = tmp_path / "out"
    target = "flutter_casadi.core.continuation:continue_branch"
    summary, n = signalled_a_second_in(runs, tmp_path, problem(tmp_path, LONG_FOLD), out, target, signum)
    (branch,) = summary["branches"]
    assert reasons(branch) == ["interrupted", "interrupted"] and 10 < n < 20000
    assert summary["plots"] == ["problem.png"] and (out / "problem.png").stat().st_size > 10_000
    assert "branch 0:" in (out / "summary.md").read_text()


def test_sigint_during_a_cycle_family_keeps_the_equilibria_and_the_orbits(runs, tmp_path):
    """``continue --periodic`` on the Hopf normal form, 0.3 s into its family of cycles (collocation
    Newton on 2000 intervals, fixed): the equilibrium branches are complete, the family ends
    interrupted."""
    family = Probe("flutter_casadi.periodic.families:continue_orbits", tmp_path / "family")
    out = tmp_path / "out"
    argv = ["continue", user_model("hopf"), "--set", "mu=-0.5", "--param", "mu", "--range", -1, 4,
            "--periodic", "--ntst", 2000, "--mesh-tol", 0, "-o", out]  # fmt: skip
    run = runs(tmp_path, argv, (family,))
    run.entered(family)
    time.sleep(0.3)
    stop = run.signal(signal.SIGINT)
    summary, n = kept_branches(out)
    assert_stopped(stop, signal.SIGINT, f"{n} points in {out}")
    *equilibria, cycles = summary["branches"]
    assert equilibria and all("interrupted" not in reasons(b) for b in equilibria)
    # at least its first orbit (under load the signal can come before the second is corrected)
    assert cycles["kind"] == "periodic" and reasons(cycles) == ["interrupted"] and cycles["n_points"] >= 1
    assert summary["plots"] == ["bifurcation.png"] and (out / "bifurcation.png").is_file()
    assert family.lines()[-1][0] == "return"  # the family returned its points, interrupted


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_during_a_segmented_family_keeps_its_orbits(runs, tmp_path, signum):
    """``run problems/deadband_fig09.toml`` (hybrid orbits of the true deadband), a second into its
    first family: the family ends there, interrupted, with its orbits, figure and summary.md written."""
    out = tmp_path / "out"
    target = "flutter_casadi.periodic.segmented_families:continue_segmented"
    summary, n = signalled_a_second_in(runs, tmp_path, PROBLEMS / "deadband_fig09.toml", out, target, signum)
    (branch,) = summary["branches"]
    assert branch["kind"] == "periodic" and "interrupted" in reasons(branch) and n >= 2
    assert summary["plots"] == ["deadband_fig09.png"] and (out / "deadband_fig09.png").is_file()
    assert "segmented (hybrid) periodic orbits" in (out / "summary.md").read_text()


def test_sigint_while_ipopt_corrects_stops_the_run(runs, tmp_path):
    """Continuation with ``corrector = "ipopt"``: the signal is sent as a call of the IPOPT solver
    begins (about 10 ms each); CasADi turns it into IPOPT's failure (and a warning, not shown), the
    corrector's ConvergenceError, and the run still stops. Tried up to five times until a signal met
    IPOPT itself (one that lands in the Python around it must stop the run as well)."""
    settings = 'settings = { corrector = "ipopt", ds = 1e-3, ds_max = 1e-3, max_steps = 5000 }'
    model = f"{MODELS / 'long_runs.py'}:deep_fold"
    text = continuation_problem(model, "ipopt", "mu", (-1.0, 2.0), "start = [1.0, 0.0]", settings)
    outcomes = []
    for attempt in range(5):
        here = tmp_path / str(attempt)
        here.mkdir()
        corrector = Probe("flutter_casadi.core.continuation:_ipopt_corrector", here / "corrector")
        solver = Probe("casadi:nlpsol", here / "ipopt", returned=True)
        out = here / "out"
        run = runs(here, ["run", problem(here, text), "-o", out], (corrector, solver))
        run.entered(solver, 20)
        time.sleep(0.001)
        stop = run.signal(signal.SIGINT)
        summary, n = kept_branches(out)
        assert_stopped(stop, signal.SIGINT, f"{n} points in {out}")
        assert reasons(summary["branches"][0])[0] == "interrupted" and n >= 20
        outcomes.append(corrector.lines()[-1][0])  # how the corrector call that met the signal ended
        if outcomes[-1] == "ConvergenceError":  # IPOPT's failure: the interrupt it swallowed
            break
    assert "ConvergenceError" in outcomes, outcomes


def test_sigint_while_casadi_builds_the_ipopt_solver(runs, tmp_path):
    """The IPOPT corrector of a family of cycles on 200 intervals takes CasADi seconds of C++ to build,
    with no signal check: the build runs in a thread the signal abandons, and the run stops at once
    (exit 130, not a crash of the abandoned thread at exit)."""
    keys = ["periodic = true", "ntst = 200", "mesh_tol = 0", 'settings = { corrector = "ipopt" }']
    text = continuation_problem(
        user_model("hopf"), "cycles", "mu", (-1.0, 1.0), *keys, "params = { mu = -0.5 }"
    )
    build = Probe("flutter_casadi.core.interrupt:interruptible", tmp_path / "build")
    out = tmp_path / "out"
    run = runs(tmp_path, ["run", problem(tmp_path, text), "-o", out], (build,))
    run.entered(build, 2)  # the equilibria's solver, then the cycles'
    time.sleep(0.5)
    stop = run.signal(signal.SIGINT)
    summary, n = kept_branches(out)
    assert_stopped(stop, signal.SIGINT, f"{n} points in {out}")
    assert [e for e, _ in build.lines()] == ["enter", "return", "enter", "KeyboardInterrupt"]
    equilibria, cycles = summary["branches"]
    assert reasons(cycles) == ["interrupted"] and "interrupted" not in reasons(equilibria)


def _descendants(pid: int) -> set[int]:
    """The processes below ``pid`` (Linux /proc)."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parents[int(entry.name)] = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


JOB_STEPS = "settings = { ds = 5e-3, ds_max = 5e-3, max_steps = 5000 }"  # a job of about a second
STUDY = continuation_problem(user_model("hopf"), "eq", "mu", (-1.0, 1.0), JOB_STEPS, "params = { mu = -0.5 }")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="finds the workers through /proc")
@pytest.mark.parametrize("executor", ["process", pytest.param("dask", marks=pytest.mark.slow)])
def test_sigint_during_a_study_stops_its_workers(runs, tmp_path, executor):
    """A study of 4 jobs on 2 workers, signalled once a job is done: the workers are terminated with
    the study, the finished jobs are kept, summary.json is marked; the same command does the rest."""
    if executor == "dask":
        pytest.importorskip("distributed")
    out = tmp_path / "out"
    argv = ["study", problem(tmp_path, STUDY), "--over", "w=1,2,3,4", "--workers", 2,
            "--executor", executor, "-o", out]  # fmt: skip
    run = runs(tmp_path, argv)

    def done() -> int:
        try:
            jobs = json.loads((out / "study.json").read_text())["jobs"]
        except (OSError, ValueError):
            return 0
        return sum(j["status"] == "ok" for j in jobs)

    run.wait_for(lambda: done() >= 1, "finished job")
    workers = _descendants(run.process.pid)
    assert len(workers) >= 2
    stop = run.signal(signal.SIGINT)
    summary = json.loads((out / "summary.json").read_text())
    kept = [j for j in summary["jobs"] if j["status"] == "ok"]
    assert_stopped(stop, signal.SIGINT, f"{len(kept)} of 4 jobs in {out} (the same command does the rest)")
    assert summary["interrupted"] is True and 1 <= len(kept) < 4
    assert {b["job"] for b in summary["branches"]} == {j["key"] for j in kept}
    deadline = time.monotonic() + STOPPED_WITHIN
    while any(map(_alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in workers if _alive(p)], "workers outlived the study"
    again = subprocess.run(
        [sys.executable, "-m", "flutter_casadi.cli", *map(str, argv)],
        capture_output=True, text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert f"4 jobs ({4 - len(kept)} run now, {len(kept)} from disk)" in again.stdout
    assert "interrupted" not in json.loads((out / "summary.json").read_text())


def test_a_signal_while_results_are_written_writes_them_as_stopped(runs, tmp_path):
    """The computation is over and its results are being written when SIGTERM comes: they are
    written again, complete, marked interrupted (nothing is left half written). (The probe holds the
    first write until the signal comes, however late on a loaded machine; the second is not held.)"""
    write = Probe("flutter_casadi.studies.io:write_results", tmp_path / "write", pause=30.0)
    out = tmp_path / "out"
    argv = ["continue", user_model("fold"), "--param", "mu", "--range", -1, 2, "--start", 1, "-o", out]
    run = runs(tmp_path, argv, (write,))
    run.entered(write)
    stop = run.signal(signal.SIGTERM)
    summary, n = kept_branches(out)
    assert_stopped(stop, signal.SIGTERM, f"{n} points in {out}")
    assert [e for e, _ in write.lines()] == ["enter", "KeyboardInterrupt", "enter", "return"]
    assert all("interrupted" not in reasons(b) for b in summary["branches"]) and n > 10


def test_a_second_signal_exits_at_once(runs, tmp_path):
    """SIGINT during the branch, then SIGTERM while what exists is being written (held there by the
    probe for 30 s): the process exits at once with 143."""
    trace = Probe("flutter_casadi.core.continuation:continue_branch", tmp_path / "branch")
    write = Probe("flutter_casadi.studies.io:write_results", tmp_path / "write", pause=30.0)
    argv = ["continue", user_model("fold"), "--param", "mu", "--range", -1, 2, "--start", 1, "-o", tmp_path]
    run = runs(tmp_path, argv, (trace, write))
    run.entered(trace)
    stop = run.signal(signal.SIGINT, signal.SIGTERM, between=write)
    assert stop.code == 143 and stop.elapsed < AT_ONCE, (stop.code, stop.elapsed, stop.err)
    assert "stopped at once" in stop.err and "Traceback" not in stop.err
