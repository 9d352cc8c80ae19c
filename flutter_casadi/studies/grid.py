"""Parameter studies: many independent continuations over a grid of parameter values, on an executor.

A :class:`Job` is one grid point: a model *name* (workers rebuild the model; CasADi graphs and the
models' closures are not picklable), the continuation and curve analyses of a problem file with the
point's values in their parameters, and a key hashed from that content. :func:`run_study_jobs` runs
jobs serially, on a local process pool (default) or on Dask, and keeps on disk, in ``OUT``::

    OUT/jobs/<key>/summary.json, branch_<id>.npz    one results directory per job (flutter_casadi.studies.io)
    OUT/study.json                                  every job, its values and status, after each job
    OUT/summary.json                                every branch of every job (ids numbered across
                                                    the study, arrays under jobs/), plus "jobs"

A job's directory is complete once its ``summary.json`` carries the ``job`` record (written last),
so a study stopped by a signal (SIGINT, SIGTERM: the workers are terminated, ``summary.json`` is
marked ``"interrupted": true``) or a crash and started again redoes only the incomplete jobs. A job
that fails (a start that does not converge, ...) is recorded with its one-line reason and keeps
what it finished; the others go on. Workers only compute; the parent writes every file.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import multiprocessing
import os
import shutil
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import closing, suppress
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

from ..core import interrupt
from ..errors import InputError, one_line
from ..model.library import load_model
from . import io
from .problem_file import Analysis, ProblemFile, load_problem_file, resolve_params

STUDY_FILE = "study.json"
JOBS = "jobs"
KINDS = ("continuation", "curve", "unsafe")  # the analyses a study job runs
EXECUTORS = ("process", "dask", "serial")
DONE = ("ok", "failed")  # statuses of a complete job directory; "crashed" jobs are redone
POLL_SECONDS = 0.1  # how often the wait for a process pool's jobs looks for a signal
START_METHOD = "forkserver"  # process-pool workers start clean, never forked from a threaded parent
# what the forkserver imports once for every worker (this module loads the numerics only when a job runs)
PRELOAD = [__name__, f"{__package__}.analyses", f"{__package__}.run"]


# ---- jobs ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Job:
    """One independent piece of a study (picklable: plain names, numbers and Analysis records).

    ``model`` is a built-in name or an absolute ``file.py:function``; ``params`` the job's own
    values (its grid point), already merged into every analysis's ``params``; ``analyses`` run in
    order (a curve continues the points of an earlier continuation of the same job).
    """

    model: str
    params: Mapping[str, float]
    analyses: tuple[Analysis, ...]

    @cached_property
    def key(self) -> str:
        """16 hex digits of the SHA-256 of the job's content: equal content, equal key, same directory."""
        text = json.dumps(io.jsonable(self.describe()), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(f"study-job-v1 {text}".encode()).hexdigest()[:16]

    @property
    def label(self) -> str:
        """``"K_psi=0.3, eps_ratio=0.0001"``: the job's values, for progress and tables."""
        return ", ".join(f"{k}={v:.6g}" for k, v in self.params.items()) or "(datum)"

    def describe(self) -> dict[str, Any]:
        """The job as JSON-ready data (its key's source, recorded in study.json)."""
        return {"model": self.model, "params": dict(self.params), "analyses": list(map(vars, self.analyses))}


def grid(over: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """Every combination of the values, the last name varying fastest; ``[{}]`` for no names."""
    names = list(over)
    return [dict(zip(names, map(float, values), strict=True)) for values in itertools.product(*over.values())]


def make_jobs(model: str, analyses: Sequence[Analysis], over: Mapping[str, Sequence[float]]) -> list[Job]:
    """One job per grid point of ``over``, running the continuation and curve ``analyses``.

    ``over`` names are parameters of ``model`` (``NAME_deg`` in degrees, stored in radians) that no
    analysis continues; :class:`InputError` (one line, naming ``--over``) otherwise.
    """
    built = load_model(model)
    runs = [a for a in analyses if a.kind in KINDS]
    if not runs:
        raise InputError("no continuation or curve analysis to run in a study")
    continued = {a.id: a.options["param"] if a.kind == "continuation" else a.options["second"] for a in runs}
    # (an unsafe analysis fixes its second parameter at each of its values: it is not varied either)
    table: dict[str, list[float]] = {}
    for text, values in over.items():
        if not len(values):
            raise InputError(f"--over {text}: no values")
        name = next(iter(resolve_params(built, {text: 0.0}, "--over ")))
        resolved = [resolve_params(built, {text: float(v)})[name] for v in values]
        which = [i for i, p in continued.items() if p == name]
        if which:
            raise InputError(f"--over {text}: {name} is continued by analysis {which[0]!r}; vary another")
        if name in table:
            raise InputError(f"--over {text}: {name} is given twice")
        table[name] = resolved
    if model.rsplit(":", 1)[0].endswith(".py"):  # workers may start elsewhere: an absolute path
        file, func = model.rsplit(":", 1)
        model = f"{Path(file).resolve()}:{func}"
    return [
        Job(model, point, tuple(replace(a, params={**a.params, **point}) for a in runs))
        for point in grid(table)
    ]


@dataclass
class Study:
    """A list of jobs and the directory their results go to."""

    jobs: list[Job]
    out_dir: Path

    def run(self, **options: Any) -> StudyResults:
        """:func:`run_study_jobs` on this study's jobs (``executor``, ``scheduler``, ``workers``, ...)."""
        return run_study_jobs(self.jobs, self.out_dir, **options)


def load_study(
    problem: str | Path | ProblemFile,
    over: Mapping[str, Sequence[float]],
    out_dir: str | Path | None = None,
    analyses: Sequence[str] | None = None,
) -> Study:
    """The study of a problem file's continuation and curve analyses over the grid ``over``.

    The problem file (a path, or one already read) is checked as ``flutter-track run`` checks it; its
    other analyses are not part of a study. ``analyses`` picks some of them by id (a curve needs its
    source picked too). Default ``out_dir``: ``results/NAME-study/``.
    """
    checked = problem if isinstance(problem, ProblemFile) else load_problem_file(problem)
    path = checked.path
    if not any(a.kind in KINDS for a in checked.analyses):
        raise InputError(f"{path}: no continuation or curve analysis to run in a study")
    runs = checked.analyses if analyses is None else _picked(checked, analyses)
    jobs = make_jobs(checked.model_name, runs, over)  # workers rebuild the model by name
    return Study(jobs, Path(out_dir) if out_dir is not None else Path("results") / f"{path.stem}-study")


def _picked(problem: ProblemFile, ids: Sequence[str]) -> list[Analysis]:
    """The continuation and curve analyses named by ``ids``, in the file's order."""
    have = {a.id: a for a in problem.analyses if a.kind in KINDS}
    unknown = [i for i in ids if i not in have]
    if unknown:
        raise InputError(f"--analysis {unknown[0]}: no continuation or curve analysis of that id")
    picked = [a for a in problem.analyses if a.id in ids]
    for a in picked:
        if a.kind in ("curve", "unsafe") and a.options["source"] not in ids:
            raise InputError(f"--analysis {a.id}: its source {a.options['source']!r} must be run too")
        missing = [c for c in a.options.get("curves", ()) if c not in ids]
        if missing:
            raise InputError(f"--analysis {a.id}: its curve {missing[0]!r} must be run too")
    return picked


# ---- one job, in a worker -----------------------------------------------------------------------


@dataclass
class Outcome:
    """What a worker returns: status ``ok``, ``failed`` or ``crashed``, reason, results by analysis
    (lists of branches; an unsafe analysis's region)."""

    status: str
    reason: str = ""
    results: dict[str, list] = field(default_factory=dict)
    elapsed: float = 0.0


def execute(job: Job) -> Outcome:
    """Run the job's analyses in order and return what they found; writes nothing.

    Any exception of a job becomes status ``failed`` with a one-line reason (what finished before it
    is kept); an interrupted continuation raises :class:`KeyboardInterrupt` (not a result).
    """
    from .analyses import branches_of, run_analysis

    start, results = time.perf_counter(), {}
    try:
        model = load_model(job.model)
        problem = ProblemFile(Path(f"{job.key}.toml"), job.label, model, {}, list(job.analyses), [])
        next_id = 0
        for analysis in job.analyses:
            result = run_analysis(problem, analysis, False, next_id, results)
            branches = branches_of(analysis.kind, result)
            if interrupt.stopping(branches) or getattr(result, "interrupted", False):
                raise KeyboardInterrupt
            results[analysis.id] = result
            next_id += len(branches)
        status, reason = "ok", ""
    except Exception as exc:  # a job's failure, whatever it is, is its result: one line
        if interrupt.stopping():  # unless a signal caused it (serially, in the parent): the study stops
            raise
        status, reason = "failed", one_line(exc, typed=True)
    return Outcome(status, reason, results, time.perf_counter() - start)


def _serial(jobs: Sequence[Job], started: Callable[[Job], None]) -> Iterator[tuple[Job, Outcome]]:
    for job in jobs:
        started(job)
        yield job, execute(job)


def _ignore_sigint() -> None:
    """In a worker: Ctrl-C (sent to the whole terminal's process group) is the parent's to handle."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _processes(jobs: Sequence[Job], workers: int) -> Iterator[tuple[Job, Outcome]]:
    context = multiprocessing.get_context(START_METHOD)
    if START_METHOD == "forkserver":  # the server imports the package once; workers fork from it
        context.set_forkserver_preload(PRELOAD)
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_ignore_sigint)
    finished = False
    try:
        futures = {pool.submit(execute, job): job for job in jobs}
        pending = set(futures)
        while pending:  # a signal is raised here, between waits, never inside the futures' locks
            with interrupt.deferred():
                done, pending = wait(pending, timeout=POLL_SECONDS, return_when=FIRST_COMPLETED)
            interrupt.check()
            for future in done:
                try:
                    outcome = future.result()
                except Exception as exc:  # a worker died (BrokenProcessPool), or the job would not pickle
                    outcome = Outcome("crashed", f"not run: {one_line(exc, typed=True)}")
                yield futures[future], outcome
        finished = True
    finally:
        if not finished:  # Ctrl-C or a crash: no worker outlives the study
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(jobs: Sequence[Job], scheduler: str | None, workers: int) -> Iterator[tuple[Job, Outcome]]:
    try:
        import logging

        from distributed import Client, LocalCluster
        from distributed import as_completed as finished_first
    except ImportError:
        raise InputError("Dask is not installed: pip install 'flutter-casadi[distributed]'") from None
    cluster, pids = None, {}
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers,
            processes=True,
            threads_per_worker=1,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
        client.run(_ignore_sigint)  # on each worker's main thread: Ctrl-C is the parent's
        pids = client.run(os.getpid)
    else:
        check_scheduler(scheduler)
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise InputError(
                f"cannot connect to the Dask scheduler {scheduler}: {one_line(exc, typed=True)}"
            ) from None
    futures: dict[Any, Job] = {}
    finished = False
    try:
        futures = {client.submit(execute, job, key=f"flutter-job-{job.key}", pure=False): job for job in jobs}
        for future in finished_first(futures):
            try:
                outcome = future.result()
            except Exception as exc:  # a lost worker, or a job the scheduler gave up on
                outcome = Outcome("crashed", f"Dask: {one_line(exc, typed=True)}")
            yield futures[future], outcome
        finished = True
    finally:
        if not finished:  # a signal or a crash: what Dask logs of the jobs dropped is no news
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
        client.cancel(list(futures))  # a remote cluster's running tasks run on: Dask cannot stop them
        client.close()
        if cluster is not None:
            if not finished:  # the local workers are killed, not waited for
                for pid in pids.values():
                    with suppress(ProcessLookupError):
                        os.kill(pid, signal.SIGKILL)
            cluster.close()


def check_scheduler(address: str, timeout: float = 5.0) -> None:
    """:class:`InputError` unless a ``tcp://HOST:PORT`` scheduler accepts a connection."""
    scheme, sep, rest = address.partition("://")
    host, colon, port = rest.rpartition(":")
    if not sep or scheme not in ("tcp", "tls") or not colon or not port.isdigit() or not host:
        raise InputError(f"malformed --scheduler {address!r}: expected tcp://HOST:PORT")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        raise InputError(f"cannot reach the Dask scheduler {address}: {one_line(exc, typed=True)}") from None


# ---- the study ----------------------------------------------------------------------------------


@dataclass
class StudyResults:
    """The outcome of :func:`run_study_jobs`: per-job records, the gathered summary, what was computed.

    ``records[key]`` is ``{"key", "params", "status" (ok | failed | crashed | pending), "reason",
    "elapsed", "dir", "branches"}``; ``computed`` lists the keys run by this call (the others were
    complete on disk); ``summary`` is the content of ``out_dir/summary.json``; ``interrupted``
    whether a signal stopped the study.
    """

    out_dir: Path
    jobs: list[Job]
    records: dict[str, dict[str, Any]]
    computed: list[str]
    summary: dict[str, Any]
    interrupted: bool = False

    def special_points(self, job: Job | str, *types: str) -> list[dict[str, Any]]:
        """The special-point records of a job's branches (of ``types``, if given), in branch order."""
        key = job if isinstance(job, str) else job.key
        branches = [b for b in self.summary["branches"] if b["job"] == key]
        return [sp for b in branches for sp in b["special_points"] if not types or sp["type"] in types]

    @property
    def failed(self) -> list[Job]:
        """The jobs that did not finish with status ``ok``."""
        return [j for j in self.jobs if self.records[j.key]["status"] != "ok"]


def run_study_jobs(
    jobs: Sequence[Job],
    out_dir: str | Path,
    executor: str = "process",
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = False,
    retry_failed: bool = False,
) -> StudyResults:
    """Run every job without a complete result in ``out_dir`` and gather all into ``summary.json``.

    ``executor``: ``"process"`` (a local pool of ``workers`` processes, default the CPU count),
    ``"dask"`` (a ``LocalCluster`` of ``workers`` processes, or the cluster of ``scheduler``, an
    address such as ``tcp://127.0.0.1:8786``; giving one implies Dask) or ``"serial"`` (in this
    process). Each finished job is written at once to ``out_dir/jobs/<key>/`` and recorded in
    ``study.json``; failed jobs are complete results too unless ``retry_failed``. ``progress``
    shows a bar of jobs (done / total) with the latest job's values. A handled signal
    (:mod:`flutter_casadi.core.interrupt`) stops the study: the workers are terminated, what finished
    stays on disk and summary.json is marked ``"interrupted": true`` (the result says
    ``interrupted``); outside :func:`~flutter_casadi.core.interrupt.handling`, Ctrl-C does the same
    and :class:`KeyboardInterrupt` is raised on.
    """
    executor = "dask" if scheduler is not None else executor
    if executor not in EXECUTORS:
        raise InputError(f"unknown executor {executor!r} (expected one of: {', '.join(EXECUTORS)})")
    if workers is not None and workers < 1:
        raise InputError(f"--workers {workers}: need at least 1")
    out, jobs = Path(out_dir), list(jobs)
    keys = [j.key for j in jobs]
    if len(set(keys)) != len(keys):
        raise InputError("the study has two identical jobs")
    done = {j.key: s for j in jobs if (s := _complete(out / JOBS / j.key, retry_failed)) is not None}
    records = {j.key: _record(j, done.get(j.key)) for j in jobs}
    todo = [j for j in jobs if j.key not in done]
    computed: list[str] = []
    models: dict[str, Any] = {}
    _write_study(out, jobs, records)
    bar = _bar(len(jobs), len(done), progress)
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo) or 1))
    if executor == "serial" or not todo:
        outcomes = _serial(todo, lambda job: bar and bar.set_postfix_str(job.label, refresh=True))
    elif executor == "process":
        outcomes = _processes(todo, workers)
    else:
        outcomes = _dask(todo, scheduler, workers)
    stopped = False
    try:
        with interrupt.partial(), closing(outcomes):  # a signal ends the loop (and the workers)
            for job, outcome in outcomes:
                if outcome.status in DONE:
                    model = models.get(job.model) or models.setdefault(job.model, load_model(job.model))
                    done[job.key] = _save(out / JOBS / job.key, job, outcome, model)
                records[job.key] = _record(job, done.get(job.key), outcome)
                computed.append(job.key)
                _write_study(out, jobs, records)
                if bar:
                    bar.set_postfix_str(f"{job.label}: {outcome.status}", refresh=False)
                    bar.update()
        stopped = interrupt.stopping()
    except KeyboardInterrupt:  # outside handling(): raised on once the summary is written
        stopped = True
        raise
    finally:
        if bar:
            bar.close()
        for job in jobs:  # a job saved just as the signal came is complete on disk: count it
            if job.key not in done and (s := _complete(out / JOBS / job.key, retry_failed)) is not None:
                done[job.key], records[job.key] = s, _record(job, s)
        _write_study(out, jobs, records)
        summary = interrupt.keep(lambda stopped: _gather(out, jobs, records, done, stopped), stopped)
    return StudyResults(out, jobs, records, computed, summary, stopped or interrupt.stopping())


def _complete(job_dir: Path, retry_failed: bool) -> dict[str, Any] | None:
    """A job directory's summary if its job record says it is complete (and not to be retried)."""
    try:
        summary = json.loads((job_dir / io.SUMMARY).read_text())
    except (OSError, ValueError):
        return None
    status = summary.get("job", {}).get("status")
    arrays = all((job_dir / b["arrays"]).is_file() for b in summary.get("branches", []))
    return summary if arrays and (status == "ok" or (status == "failed" and not retry_failed)) else None


def _record(job: Job, summary: Mapping[str, Any] | None, outcome: Outcome | None = None) -> dict[str, Any]:
    if summary is not None:
        return dict(summary["job"])
    status, reason = (outcome.status, outcome.reason) if outcome else ("pending", "")
    return {"key": job.key, "params": dict(job.params), "status": status, "reason": reason}


def _save(job_dir: Path, job: Job, outcome: Outcome, model: Any) -> dict[str, Any]:
    """Write one finished job's results directory; the job record goes last (the completion mark)."""
    from .run import save_analysis

    shutil.rmtree(job_dir, ignore_errors=True)  # an earlier, incomplete attempt
    io.start_results(job_dir, model, _common([a.params for a in job.analyses]))
    results = outcome.results
    records = [save_analysis(job_dir, model, a, results[a.id]) for a in job.analyses if a.id in results]
    record = {**_record(job, None, outcome), "elapsed": outcome.elapsed, "dir": f"{JOBS}/{job.key}"}
    io.update_summary(job_dir, analyses=records, job=record)
    return json.loads((job_dir / io.SUMMARY).read_text())


def _write_study(out: Path, jobs: Sequence[Job], records: Mapping[str, dict[str, Any]]) -> None:
    study = {"jobs": [{**records[j.key], "job": j.describe()} for j in jobs]}
    out.mkdir(parents=True, exist_ok=True)
    io.write_json(out / STUDY_FILE, study)


def _gather(
    out: Path, jobs: Sequence[Job], records, done: Mapping[str, dict[str, Any]], stopped: bool = False
) -> dict[str, Any]:
    """``out/summary.json``: every complete job's branches renumbered across the study, and the jobs
    (marked ``"interrupted": true`` after a stop)."""
    branches, entries = [], []
    for job in jobs:
        own = done.get(job.key, {}).get("branches", [])
        ids = {b["id"]: len(branches) + k for k, b in enumerate(own)}
        for b in own:
            parent, where = b.get("parent"), f"{JOBS}/{job.key}/{b['arrays']}"
            parent = [ids.get(parent[0], parent[0]), parent[1]] if parent else None
            branches.append({**b, "id": ids[b["id"]], "parent": parent, "arrays": where, "job": job.key})
            branches[-1]["job_params"] = dict(job.params)
        entries.append({**records[job.key], "branches": list(ids.values())})
    first = next(iter(done.values()), {"model": jobs[0].model if jobs else "", "state_names": []})
    summary = {
        "model": first["model"],
        "params": _common([d["params"] for d in done.values()]),
        "state_names": first["state_names"],
        "over": {k: sorted({j.params[k] for j in jobs}) for k in (jobs[0].params if jobs else {})},
        "jobs": entries,
        "branches": branches,
        "plots": _unsafe_plot(out, jobs, done),
        **({"interrupted": True} if stopped else {}),
    }
    io.write_json(out / io.SUMMARY, summary)  # the package's atomic JSON writer
    return summary


def _unsafe_plot(out: Path, jobs: Sequence[Job], done: Mapping[str, dict[str, Any]]) -> list[str]:
    """``out/unsafe.png``: the unsafe regions of every complete job's unsafe analyses on one panel
    (the region against the study's values); ``[]`` without any."""
    found = [
        (job, a)
        for job in jobs
        for a in done.get(job.key, {}).get("analyses", [])
        if a.get("kind") == "unsafe"
    ]
    if not found:
        return []
    from ..plot.unsafe import plot_unsafe_regions
    from .unsafe import UnsafeRegion

    regions = [UnsafeRegion.from_record(a) for _, a in found]
    labels = [job.label + (f" ({a['id']})" if len(found) > len(jobs) else "") for job, a in found]
    plot_unsafe_regions(regions, labels, out / "unsafe.png")
    return ["unsafe.png"]


def _common(tables: Sequence[Mapping[str, float]]) -> dict[str, float]:
    return {k: v for k, v in tables[0].items() if all(t.get(k) == v for t in tables)} if tables else {}


def _bar(total: int, initial: int, show: bool):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc="study", unit="job", dynamic_ncols=True) if show else None
