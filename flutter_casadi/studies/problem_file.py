"""Problem files: one study a TOML file, read and checked here (run by :mod:`flutter_casadi.studies.run`).

A problem names a model, overrides some of its parameters, lists analyses and describes the
figure. Every key is checked: an unknown key, a wrong type, an unknown model or parameter is an
:class:`~flutter_casadi.errors.InputError` of one line naming the file, the key and what was
expected. The tables of :class:`~flutter_casadi.studies.schema.Key` in
:mod:`flutter_casadi.studies.schema` are the schema's single source (``flutter-track run --help``
prints them; README documents them with an example). In short::

    title = "..."              model = "basic-freeplay"  (or path/to/file.py:function, beside the file)
    [params]                   overrides of the datum; NAME_deg = an angle in degrees
    [[analysis]]               id, kind (profile | modes | sweep | map | continuation | curve | simulate |
                               classification | unsafe | segmented), [analysis.params]

A piecewise-smooth model (``basic-deadband``, a true freeplay) takes the ``segmented`` analyses (and
``profile``); a smooth model takes every other kind.
    [[panel]]                  analysis (id or ids), plot, x, y, scale = "deg", deadband = true, ...
    [figure]                   title, size, columns, dpi
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InputError, parsed_file
from ..model.library import SMOOTHED, load_model
from .schema import (
    COMMON,
    DEFAULT_PLOT,
    FIGURE,
    KINDS,
    PANEL,
    PIECEWISE_KINDS,
    PLOTS,
    TOP,
    check_table,
    is_number,
    short,
)

if TYPE_CHECKING:
    from ..model.ode import Model
    from ..model.piecewise import PiecewiseModel


def _check_param(model: Model, name: str, where: str) -> None:
    try:
        model.check_param(name)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def resolve_params(model: Model, table: Mapping[str, Any], where: str = "") -> dict[str, float]:
    """Parameter overrides by name; ``NAME_deg`` gives parameter ``NAME`` in degrees (stored in radians).

    Errors name the key as ``WHERE + KEY`` (e.g. ``where="params."``).
    """
    out: dict[str, float] = {}
    for key, value in table.items():
        name, factor = key, 1.0
        if key not in model.params and key.endswith("_deg") and key[:-4] in model.params:
            name, factor = key[:-4], math.pi / 180.0
        _check_param(model, name if name in model.params else key, f"{where}{key}")
        if not is_number(value):
            raise InputError(f"{where}{key}: expected a number, got {short(value)}")
        out[name] = float(value) * factor
    return out


# ---- the problem as read ---------------------------------------------------------------------------


@dataclass
class Analysis:
    """One analysis: its ``id``, ``kind``, parameter overrides (file's, then its own) and options."""

    id: str
    kind: str
    params: dict[str, float]
    options: dict[str, Any]


@dataclass
class ProblemFile:
    """A checked problem file: the model, the file-level overrides, the analyses and the panels."""

    path: Path
    title: str
    model: Model
    params: dict[str, float]
    analyses: list[Analysis]
    panels: list[dict[str, Any]]
    figure: dict[str, Any] = field(default_factory=dict)
    model_name: str = ""  # as load_model takes it (a user model's path resolved beside the file)

    @property
    def name(self) -> str:
        return self.path.stem

    def analysis(self, id: str) -> Analysis:
        return next(a for a in self.analyses if a.id == id)


def load_problem_file(
    path: str | Path, overrides: Mapping[str, Mapping[str, Any]] | None = None
) -> ProblemFile:
    """Read and check a problem file; :class:`InputError` ``"FILE: KEY: ..."`` on any fault.

    ``overrides`` (``{analysis id: {key: value}}``) change keys of the file's analyses before the
    checks, as if written there: a table merges into the file's table key by key (``{"settings":
    {"max_steps": 15}}`` changes one setting), any other value replaces the file's or adds the key.
    An id that names no analysis of the file is an :class:`InputError`.
    """
    path = Path(path)
    data = parsed_file(
        path, tomllib.loads, tomllib.TOMLDecodeError, f"problem file not found: {path}", "malformed TOML: {}"
    )
    try:
        if overrides:
            _override(data, overrides)
        return _problem(path, data)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def _override(data: dict[str, Any], overrides: Mapping[str, Mapping[str, Any]]) -> None:
    tables = {t.get("id"): t for t in data.get("analysis", []) if isinstance(t, dict)}
    for id, keys in overrides.items():
        if id not in tables:
            raise InputError(
                f"override of analysis {id!r}: no such analysis (have: {', '.join(map(str, tables))})"
            )
        _merge(tables[id], keys)


def _merge(table: dict[str, Any], keys: Mapping[str, Any]) -> None:
    for key, value in keys.items():
        if isinstance(value, Mapping) and isinstance(table.get(key), dict):
            _merge(table[key], value)
        else:
            table[key] = dict(value) if isinstance(value, Mapping) else value


def _problem(path: Path, data: dict[str, Any]) -> ProblemFile:
    top = check_table(data, TOP, "top level")
    model_name = _model_name(path, top["model"])
    model = load_model(model_name)
    params = resolve_params(model, top["params"], "params.")
    analyses: list[Analysis] = []
    for i, table in enumerate(top["analysis"]):
        source = table.get("source") if table.get("kind") in ("curve", "unsafe") else None
        analyses.append(_analysis(_source_model(model, analyses, source), params, table, f"analysis[{i}]"))
    if not analyses:
        raise InputError("no [[analysis]] tables")
    ids = [a.id for a in analyses]
    repeated = sorted({i for i in ids if ids.count(i) > 1})
    if repeated:
        raise InputError(f"analysis ids must be unique: {repeated[0]!r} is repeated")
    for a in analyses:
        if a.kind == "curve":
            source = next((b for b in analyses[: analyses.index(a)] if b.id == a.options["source"]), None)
            if source is None or source.kind != "continuation":
                raise InputError(
                    f"analysis {a.id!r}.source: {a.options['source']!r} is no earlier continuation analysis"
                )
            a.options["range"] = a.options["range"] or source.options["range"]
        if a.kind == "classification":
            run = next((b for b in analyses[: analyses.index(a)] if b.id == a.options["simulation"]), None)
            usable = run is not None and run.kind == "simulate" and run.options["lyapunov"]
            if not (usable and run.options["section"]):
                raise InputError(
                    f"analysis {a.id!r}.simulation: {a.options['simulation']!r} is no earlier simulate "
                    "analysis with a section and lyapunov = true"
                )
        if a.kind == "unsafe":
            _unsafe(a, analyses[: analyses.index(a)], _source_model(model, analyses, a.options["source"]))
    panels = [_panel(model, analyses, table, f"panel[{i}]") for i, table in enumerate(top["panel"])]
    if not panels:
        panels = [_panel(model, analyses, {"analysis": a.id}, f"analysis {a.id!r}") for a in analyses]
    figure = check_table(top["figure"], FIGURE, "figure")
    title = top["title"] or path.stem
    return ProblemFile(path, title, model, params, analyses, panels, figure, model_name)


def _source_model(model: Model, earlier: list[Analysis], source: Any) -> Model:
    """The model of the earlier analysis ``source`` (its ``model = NAME``), else the file's ``model``:
    what a curve or an unsafe analysis works on. Unknown sources are refused later."""
    named = next((b.options.get("model") for b in earlier if b.id == source), None)
    return load_model(named) if named else model


def _unsafe(a: Analysis, earlier: list[Analysis], model: Model) -> None:
    """An unsafe analysis: its source an earlier continuation with cycles, its values, its state, its
    curves earlier curve analyses in the same two parameters."""
    o = a.options
    source = next((b for b in earlier if b.id == o["source"]), None)
    if source is None or source.kind != "continuation" or not source.options["periodic"]:
        raise InputError(
            f"analysis {a.id!r}.source: {o['source']!r} is no earlier continuation analysis with cycles "
            "(periodic = true)"
        )
    if o["second"] == source.options["param"]:
        raise InputError(f"analysis {a.id!r}.second: {o['second']!r} is the source's continued parameter")
    if bool(o["values"]) == bool(o["second_range"]):
        raise InputError(f"analysis {a.id!r}: give either values or second_range (with n)")
    if o["second_range"]:
        lo, hi = o["second_range"]
        o["values"] = [lo + (hi - lo) * k / (o["n"] - 1) for k in range(o["n"])]
    for name in o["curves"]:
        curve = next((b for b in earlier if b.id == name and b.kind == "curve"), None)
        origin = next((b for b in earlier if curve and b.id == curve.options["source"]), None)
        plane = (origin.options["param"], curve.options["second"]) if curve and origin else ()
        if plane != (source.options["param"], o["second"]):
            raise InputError(
                f"analysis {a.id!r}.curves: {name!r} is no earlier curve analysis in "
                f"({source.options['param']}, {o['second']})"
            )
    o["amplitude"] = o["amplitude"] or model.states[0]
    try:
        model.state_index(o["amplitude"])
    except InputError as exc:
        raise InputError(f"analysis {a.id!r}.amplitude: {exc}") from None


def _model_name(path: Path, name: str) -> str:
    """A user model's file is looked up beside the problem file first."""
    if ":" in name and name.rsplit(":", 1)[0].endswith(".py"):
        file, func = name.rsplit(":", 1)
        beside = path.parent / file
        if not Path(file).is_absolute() and beside.is_file():
            return f"{beside}:{func}"
    return name


def _analysis(model: Model, params: dict[str, float], table: dict[str, Any], where: str) -> Analysis:
    kind = table.get("kind")
    if kind not in KINDS:
        raise InputError(f"{where}.kind: expected one of {', '.join(KINDS)}, got {short(kind)}")
    where = f"{where} ({table.get('id', kind)})"
    options = check_table(table, {**COMMON, **KINDS[kind]}, where)
    if options.get("model"):  # a map of another model: the file's overrides it has apply
        try:
            model = load_model(options["model"])
        except InputError as exc:
            raise InputError(f"{where}.model: {exc}") from None
    params = {k: v for k, v in params.items() if k in model.params}
    _check_model_kind(model, kind, f"{where}.kind")
    own = resolve_params(model, options.pop("params"), f"{where}.params.")
    if kind in ("continuation", "curve", "segmented"):
        options["settings"] = _settings(options["settings"], f"{where}.settings")
    for key in ("param", "x", "y", "second"):
        if key in KINDS[kind]:
            _check_param(model, options[key], f"{where}.{key}")
    state = options.get("state")
    starts = options.get("start") or ([state] if state else [])
    if kind == "segmented":
        starts = [start["state"] for start in starts]
        _check_start_value(model, {**params, **own}, options["param"], options["range"], where)
    if kind == "simulate":
        starts = [starts]
        options["state_names"] = list(model.states)
        if options["section"] is not None:
            try:
                model.state_index(options["section"]["state"])
            except InputError as exc:
                raise InputError(f"{where}.section: {exc}") from None
    for name in options.get("orbit_bounds") or {}:
        try:
            model.state_index(name)
        except InputError as exc:
            raise InputError(f"{where}.orbit_bounds: {exc}") from None
    for y in starts:
        if len(y) != model.n_states:
            raise InputError(
                f"{where}: a state needs {model.n_states} values ({', '.join(model.states)}), got {len(y)}"
            )
    return Analysis(options.pop("id"), options.pop("kind"), {**params, **own}, options)


def _check_model_kind(model: Model | PiecewiseModel, kind: str, where: str) -> None:
    """A piecewise-smooth model takes the kinds of ``PIECEWISE_KINDS`` only, a smooth one all others."""
    piecewise = hasattr(model, "surfaces")
    if piecewise and kind not in PIECEWISE_KINDS:
        twin = f" (or the smoothed model {SMOOTHED[model.name]!r})" if model.name in SMOOTHED else ""
        raise InputError(
            f"{where}: {kind!r} takes a smooth model, and {model.name!r} is piecewise-smooth: "
            f'use kind = "segmented"{twin}'
        )
    if not piecewise and kind == "segmented":
        raise InputError(
            f"{where}: 'segmented' takes a piecewise-smooth model (basic-deadband, gimballed-deadband), "
            f'and {model.name!r} is smooth: use kind = "continuation"'
        )


def _check_start_value(
    model: PiecewiseModel, params: Mapping[str, float], param: str, span: tuple[float, float], where: str
) -> None:
    """The simulations' value of ``param`` (the analysis's or the datum) lies in ``span``."""
    value = params.get(param, model.params[param])
    if not span[0] <= value <= span[1]:
        raise InputError(
            f"{where}.range: the start value {param} = {value:g} (of params or the datum) is outside "
            f"[{span[0]:g}, {span[1]:g}]"
        )


def _settings(table: dict[str, Any], where: str) -> dict[str, Any]:
    """A table of :class:`~flutter_casadi.core.continuation.Settings` fields, checked and normalised."""
    if not table:
        return {}
    from ..core.continuation import Settings

    defaults = Settings()
    fields = {f.name: getattr(defaults, f.name) for f in dataclasses.fields(Settings)}
    for key, value in table.items():
        if key not in fields:
            raise InputError(f"{where}.{key}: unknown setting (expected one of: {', '.join(fields)})")
        want = type(fields[key])
        ok = isinstance(value, want) or (want is float and is_number(value))
        if not ok or isinstance(value, bool) != isinstance(fields[key], bool):
            raise InputError(f"{where}.{key}: expected {want.__name__}, got {short(value)}")
    return {k: float(v) if isinstance(fields[k], float) else v for k, v in table.items()}


def _panel(model: Model, analyses: list[Analysis], table: dict[str, Any], where: str) -> dict[str, Any]:
    panel = check_table(table, PANEL, where)
    ids = {a.id: a for a in analyses}
    unknown = [i for i in panel["analysis"] if i not in ids]
    if unknown:
        raise InputError(f"{where}.analysis: no analysis {unknown[0]!r} (have: {', '.join(ids)})")
    kinds = {ids[i].kind for i in panel["analysis"]}
    plot = panel["plot"] or DEFAULT_PLOT[ids[panel["analysis"][0]].kind]
    if plot not in PLOTS:
        raise InputError(f"{where}.plot: expected one of {', '.join(PLOTS)}, got {plot!r}")
    if not kinds <= set(PLOTS[plot]):
        raise InputError(
            f"{where}.plot: {plot!r} draws {'/'.join(PLOTS[plot])} analyses, not {'/'.join(kinds)}"
        )
    if len(panel["analysis"]) > 1 and plot not in ("bifurcation", "time-history", "phase-plane", "orbits"):
        raise InputError(
            f"{where}.analysis: only bifurcation, time-history and phase-plane panels draw several"
        )
    for axis in ("x", "y"):  # states of a simulation's panels
        if (
            plot in ("time-history", "phase-plane", "poincare", "orbits", "motions")
            and panel[axis] is not None
        ):
            try:
                model.state_index(panel[axis])
            except InputError as exc:
                raise InputError(f"{where}.{axis}: {exc}") from None
    if panel["deadband"] is True:  # the first analysis's delta, in radians
        if "delta" not in model.params:
            raise InputError(f"{where}.deadband: model {model.name!r} has no parameter 'delta'; give a value")
        panel["deadband"] = ids[panel["analysis"][0]].params.get("delta", model.params["delta"])
    panel["deadband"] = panel["deadband"] or None
    panel["plot"] = plot
    return panel
