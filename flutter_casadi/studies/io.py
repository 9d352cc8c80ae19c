"""Results on disk: ``DIR/summary.json`` and one NPZ of arrays per branch beside it.

The layout is the contract of design.md::

    {"model": NAME, "params": {name: value}, "state_names": [...],
     "branches": [{"id", "kind", "parameters", "n_points", "special_points": [...],
                   "arrays": "branch_<id>.npz", "stop_reason": [{"reason", "message"}, ...],
                   "parent", "notes"}],
     "plots": ["NAME.png", ...], "commit": HASH | null,
     "interrupted": true (only after SIGINT or SIGTERM)}

``commit`` is the code that made the results (:func:`code_commit`).

``stop_reason`` names why each end of a branch ended (one entry, or two for a branch traced both
ways from its start, in branch order): ``reason`` is a
:class:`~flutter_casadi.core.branch.StopReason` value, ``message`` says where and why.

A special point is ``{"type", "index", "params": {all by name}, "state": [in state_names order],
"omega", "period", "max", "min", "eigenvalues" | "multipliers", "stable", "located"}`` (keys
beyond ``type``/``params``/``state`` only where the point has them; complex numbers as
``[re, im]`` pairs; ``max``/``min`` in state order). ``branch_<id>.npz`` holds one array per value
column of the branch (continued parameters, states or ``max_NAME``/``min_NAME``/``period``),
``stable`` (1, 0, -1 undefined) and ``arclength``; also ``u`` (points x unknowns) when all points
share one layout, which is enough to restart a continuation from any saved point.

Writing is incremental: :func:`write_branch` adds or replaces one branch and rewrites
``summary.json`` atomically, so a run that calls it after every finished branch (and on interrupt)
always leaves everything computed so far readable by :func:`read_results`.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.branch import Branch, Point, SpecialPoint, Stop, StopReason
from ..errors import InputError, parsed_file
from ..model.ode import Model

SUMMARY = "summary.json"
_SPECIAL_SCALARS = ("omega", "period", "stable", "located", "residual", "error", "orbit_error")
_SPECIAL_PER_STATE = ("max", "min")
_SPECIAL_SPECTRA = ("eigenvalues", "multipliers")


def code_commit() -> str | None:
    """The ``git rev-parse HEAD`` of the package's own checkout, ``+dirty`` when a tracked file of the
    package's code differs from it (``git status --porcelain`` below the package: results written into
    the checkout do not count); None outside a git checkout that tracks the package, or without git.

    Never raises and prints nothing (git's output is captured, each call times out after 5 s).
    """
    package = Path(__file__).resolve().parent.parent

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(
                ["git", "-C", str(package), *args],
                capture_output=True,
                text=True,
                timeout=5,
                env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"},
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    head = git("rev-parse", "HEAD")
    if not head or not git("ls-files", "--", "__init__.py"):  # no checkout, or not the package's
        return None
    status = git("status", "--porcelain", "--untracked-files=no", "--", ".")
    return head if status == "" else f"{head}+dirty" if status else None


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars/arrays, complex numbers, paths and tuples made JSON-safe.

    Complex numbers become ``[re, im]``; NaN and infinities become ``None`` (strict JSON has neither).
    """
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (complex, np.complexfloating)):
        return [jsonable(float(value.real)), jsonable(float(value.imag))]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    return value


def complex_pairs(values: Iterable[complex]) -> list[list[float | None]]:
    """Complex values as a list of ``[re, im]`` pairs."""
    return [jsonable(complex(v)) for v in np.asarray(values, dtype=complex).ravel()]


def special_point_record(sp: SpecialPoint, state_names: Sequence[str]) -> dict[str, Any]:
    """The summary.json record of one special point."""
    record: dict[str, Any] = {
        "type": sp.type,
        "index": int(sp.index),
        "params": jsonable(sp.params),
        "state": jsonable(np.asarray(sp.state, dtype=float).ravel()),
    }
    for key in _SPECIAL_SCALARS:
        if key in sp.data and sp.data[key] is not None:
            record[key] = jsonable(sp.data[key])
    for key in _SPECIAL_PER_STATE:
        if key in sp.data:
            record[key] = jsonable(_in_state_order(sp.data[key], state_names))
    for key in _SPECIAL_SPECTRA:
        if key in sp.data:
            record[key] = complex_pairs(sp.data[key])
    return record


def _in_state_order(value: Any, state_names: Sequence[str]) -> list[float]:
    if isinstance(value, Mapping):
        return [float(value.get(name, np.nan)) for name in state_names]
    return [float(v) for v in np.asarray(value, dtype=float).ravel()]


def branch_record(branch: Branch) -> dict[str, Any]:
    """The summary.json record of one branch (its arrays file named ``branch_<id>.npz``)."""
    return {
        "id": int(branch.id),
        "kind": branch.kind,
        "parameters": list(branch.parameters),
        "n_points": branch.n_points,
        "special_points": [special_point_record(sp, branch.state_names) for sp in branch.special],
        "arrays": f"branch_{branch.id}.npz",
        "stop_reason": [{"reason": stop.reason.value, "message": stop.message} for stop in branch.stops],
        "counters": dict(branch.counters),
        "parent": jsonable(branch.parent),
        "notes": list(branch.notes),
    }


def branch_arrays(branch: Branch) -> dict[str, np.ndarray]:
    """The arrays saved for a branch: its value columns, ``stable``, ``arclength``, and ``u``."""
    arrays = branch.arrays()
    sizes = {np.size(p.u) for p in branch.points}
    if len(sizes) == 1:
        arrays["u"] = np.array([np.ravel(p.u) for p in branch.points], dtype=float)
    return arrays


def _atomic_write(path: Path, write) -> None:
    """Write through a temporary file in the same directory and rename it into place."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_json(path: Path, data: Mapping[str, Any]) -> None:
    text = json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n"
    _atomic_write(path, lambda tmp: tmp.write_text(text))


def _save_npz(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    _atomic_write(path, write)


def write_arrays(out_dir: str | Path, name: str, arrays: Mapping[str, np.ndarray]) -> str:
    """Save ``arrays`` as ``out_dir/name`` (NPZ, atomically); returns ``name``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _save_npz(out / name, {k: np.asarray(v) for k, v in arrays.items()})
    return name


def start_results(
    out_dir: str | Path,
    model: Model,
    params: Mapping[str, float] | None = None,
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Begin a fresh ``out_dir/summary.json`` with no branches (replacing an earlier one), recording
    the code's commit (:func:`code_commit`).

    ``params`` are the run's overrides of the model's datum values; ``extra`` adds top-level keys.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = {
        "model": model.name,
        "params": {**model.params, **{k: float(v) for k, v in (params or {}).items()}},
        "state_names": list(model.states),
        "branches": [],
        "plots": [],
        "commit": code_commit(),
        **(extra or {}),
    }
    write_json(out / SUMMARY, summary)
    return out / SUMMARY


def write_branch(
    out_dir: str | Path,
    branch: Branch,
    model: Model | None = None,
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Save one branch's arrays and add (or replace, by id) its record in ``out_dir/summary.json``.

    Safe to call after every finished branch and on interrupt: both files are replaced atomically,
    so the directory is always a consistent, readable result. Without a summary yet, one is started
    from ``model`` and the branch's parameters. ``extra`` adds keys to the branch's record (e.g. the
    study analysis it belongs to). Returns the summary path.
    """
    out = Path(out_dir)
    path = out / SUMMARY
    if not path.is_file():
        if model is None:
            raise InputError(f"no {SUMMARY} in {out} to add branch {branch.id} to (give the model)")
        start_results(out, model, branch.params)
    summary = json.loads(path.read_text())
    record = {**branch_record(branch), **(extra or {})}
    _save_npz(out / record["arrays"], branch_arrays(branch))
    others = [b for b in summary["branches"] if b.get("id") != record["id"]]
    summary["branches"] = sorted([*others, record], key=lambda b: b["id"])
    write_json(path, summary)
    return path


def write_results(
    branches: Sequence[Branch],
    model: Model,
    params: Mapping[str, float],
    out_dir: str | Path,
    plots: Sequence[str | Path] = (),
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``out_dir/summary.json`` and every branch's NPZ afresh (replacing an earlier summary).

    ``params`` are the run's parameter values (overrides of the model's datum); ``plots`` names PNG
    files already written beside the summary; ``extra`` adds top-level keys. Returns the summary path.
    """
    path = start_results(out_dir, model, params, {**(extra or {}), "plots": [Path(p).name for p in plots]})
    for branch in branches:
        write_branch(out_dir, branch)
    return path


def update_summary(out_dir: str | Path, **keys: Any) -> None:
    """Set top-level keys of an existing ``out_dir/summary.json`` (e.g. ``plots``, ``analyses``)."""
    path = Path(out_dir) / SUMMARY
    summary = json.loads(path.read_text())
    summary.update(keys)
    write_json(path, summary)


def read_results(out_dir: str | Path) -> tuple[dict[str, Any], dict[int, dict[str, np.ndarray]]]:
    """``(summary, {branch id: arrays})`` from a results directory; :class:`InputError` if unreadable."""
    out = Path(out_dir)
    path = out / SUMMARY
    summary = parsed_file(
        path, json.loads, json.JSONDecodeError, f"no {SUMMARY} in {out}", "not valid JSON ({})"
    )
    arrays: dict[int, dict[str, np.ndarray]] = {}
    for record in summary.get("branches", []):
        npz = out / record["arrays"]
        if not npz.is_file():
            raise InputError(f"{path}: branch {record['id']} names {record['arrays']}, which is missing")
        with np.load(npz) as data:
            arrays[int(record["id"])] = {k: data[k] for k in data.files}
    return summary, arrays


def load_branches(out_dir: str | Path) -> list[Branch]:
    """The branches of a results directory rebuilt as :class:`Branch` objects (for plots and restarts).

    Points get their saved values, stability, arclength and ``u`` (empty where ``u`` was not saved);
    special points their record's data (complex pairs back to complex arrays); ``Point.spectrum``
    where the branch saved one.
    """
    summary, arrays = read_results(out_dir)
    names = summary.get("state_names", [])
    branches = []
    for record in summary["branches"]:
        data = arrays[int(record["id"])]
        columns = [k for k in data if k not in ("stable", "arclength", "u", "spectrum")]
        n = len(data["stable"])
        points = [
            Point(
                u=data["u"][k] if "u" in data else np.zeros(0),
                values={c: float(data[c][k]) for c in columns},
                stable=None if data["stable"][k] < 0 else bool(data["stable"][k]),
                arclength=float(data["arclength"][k]) if "arclength" in data else 0.0,
                spectrum=data["spectrum"][k] if "spectrum" in data else np.zeros(0, complex),
            )
            for k in range(n)
        ]
        parent = record.get("parent")
        branch = Branch(
            kind=record["kind"],
            parameters=list(record["parameters"]),
            params=dict(summary["params"]),
            state_names=list(names),
            points=points,
            special=[_special_from_record(sp, names) for sp in record["special_points"]],
            stops=[Stop(StopReason(s["reason"]), s["message"]) for s in record.get("stop_reason", ())],
            id=int(record["id"]),
            parent=tuple(parent) if parent is not None else None,
            notes=list(record.get("notes", ())),
        )
        branches.append(branch)
    return branches


def _special_from_record(record: Mapping[str, Any], names: Sequence[str]) -> SpecialPoint:
    data: dict[str, Any] = {k: record[k] for k in _SPECIAL_SCALARS if k in record}
    for key in _SPECIAL_PER_STATE:
        if key in record:
            data[key] = dict(zip(names, np.array(record[key], dtype=float), strict=False))
    for key in _SPECIAL_SPECTRA:
        if key in record:
            pairs = np.array(record[key], dtype=float).reshape(-1, 2)
            data[key] = pairs[:, 0] + 1j * pairs[:, 1]
    return SpecialPoint(
        type=record["type"],
        index=int(record.get("index", -1)),
        params={k: np.nan if v is None else float(v) for k, v in record["params"].items()},
        state=np.array(record["state"], dtype=float),
        data=data,
    )
