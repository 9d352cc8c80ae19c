"""The problem-file schema: the value checks and the tables of :class:`Key` (the single source of
what a problem file may hold: :mod:`flutter_casadi.studies.problem_file` reads files against it, and
``flutter-track run --help`` prints it through :func:`schema_help`).

Each check returns the normalised value or raises :class:`_Expected` with what was expected;
:func:`check_table` turns that into an :class:`~flutter_casadi.errors.InputError` of one line
naming the table and the key.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import InputError

# ---- value checks: each returns the normalised value or raises _Expected ---------------------------


class _Expected(Exception):
    """A value did not fit its key; the message says what was expected."""


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(v: Any) -> float:
    if not is_number(v):
        raise _Expected("a number")
    return float(v)


def _positive_int(v: Any) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or v < 2:
        raise _Expected("an integer >= 2")
    return v


def _index(v: Any) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or v < 0:
        raise _Expected("an integer >= 0")
    return v


def _string(v: Any) -> str:
    if not isinstance(v, str) or not v:
        raise _Expected("a non-empty string")
    return v


def _boolean(v: Any) -> bool:
    if not isinstance(v, bool):
        raise _Expected("true or false")
    return v


def _numbers(v: Any) -> list[float]:
    if not isinstance(v, list) or not all(is_number(x) for x in v):
        raise _Expected("a list of numbers")
    return [float(x) for x in v]


def _range(v: Any) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2 or not all(is_number(x) for x in v) or not v[0] < v[1]:
        raise _Expected("[LO, HI] with LO < HI")
    return float(v[0]), float(v[1])


def _positive(v: Any) -> float:
    if not is_number(v) or v <= 0:
        raise _Expected("a positive number")
    return float(v)


def _scale_name(v: Any) -> str:
    if v not in ("linear", "log"):
        raise _Expected('"linear" or "log"')
    return v


def _scale_pair(v: Any) -> list[str]:
    if not isinstance(v, list) or len(v) != 2:
        raise _Expected('two scales, e.g. ["linear", "log"]')
    return [_scale_name(x) for x in v]


def _mode(v: Any) -> int | str:
    if isinstance(v, str) and v:
        return v
    return _index(v)


def _frequency(v: Any) -> str:
    if v not in ("modulus", "imaginary"):
        raise _Expected('"modulus" or "imaginary"')
    return v


def _section(v: Any) -> dict[str, Any]:
    if (
        not isinstance(v, dict)
        or not isinstance(v.get("state"), str)
        or set(v) - {"state", "value", "direction"}
    ):
        raise _Expected("{state = NAME, value = NUMBER, direction = 1 | -1 | 0}")
    direction = v.get("direction", 1)
    if direction not in (-1, 0, 1) or not is_number(v.get("value", 0.0)):
        raise _Expected("{state = NAME, value = NUMBER, direction = 1 | -1 | 0}")
    return {"state": v["state"], "value": float(v.get("value", 0.0)), "direction": int(direction)}


def _profile_quantity(v: Any) -> str:
    if v not in ("moment", "slope-at-zero"):
        raise _Expected('"moment" or "slope-at-zero"')
    return v


def _method(v: Any) -> str:
    from ..simulation.integrate import METHODS

    if v not in METHODS:
        raise _Expected(f"one of {', '.join(METHODS)}")
    return v


def _non_negative(v: Any) -> float:
    if not is_number(v) or v < 0:
        raise _Expected("a number >= 0")
    return float(v)


def _log_axes(v: Any) -> str:
    if v not in ("", "x", "y", "xy"):
        raise _Expected('"x", "y" or "xy"')
    return v


def _grid(v: Any) -> tuple[int, int]:
    if not isinstance(v, list) or len(v) != 2:
        raise _Expected("[NX, NY], integers >= 2")
    return _positive_int(v[0]), _positive_int(v[1])


def _size(v: Any) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2 or not all(is_number(x) and x > 0 for x in v):
        raise _Expected("[WIDTH, HEIGHT] in inches")
    return float(v[0]), float(v[1])


def _names(v: Any) -> list[str]:
    if isinstance(v, str) and v:
        return [v]
    if isinstance(v, list) and v and all(isinstance(x, str) and x for x in v):
        return list(v)
    raise _Expected("a name or a list of names")


CURVE_POINTS = ("HB", "LP", "BP", "LPC", "PD", "NS", "HOM")  # the types a curve analysis continues


def _curve_points(v: Any) -> list[str]:
    names = _names(v)
    if not set(names) <= set(CURVE_POINTS):
        raise _Expected(f"types among {', '.join(CURVE_POINTS)}")
    return names


def _starts(v: Any) -> list[list[float]]:
    if isinstance(v, list) and v and all(is_number(x) for x in v):
        return [[float(x) for x in v]]
    if isinstance(v, list) and v and all(isinstance(s, list) and s and all(map(is_number, s)) for s in v):
        return [[float(x) for x in s] for s in v]
    raise _Expected("a state [Y1, Y2, ...] or a list of states")


def _simulated_orbits(v: Any, form: str, extra: tuple[str, ...]) -> list[dict[str, Any]]:
    """A table or list of tables ``{state = [...], t_end = T}`` (and the keys ``extra``): the orbits
    simulations settle on, normalised to a list of dicts."""
    if isinstance(v, dict):
        v = [v]
    if not isinstance(v, list) or not v or not all(isinstance(x, dict) for x in v):
        raise _Expected(form)
    if any(set(x) - {"state", "t_end", *extra} for x in v):
        raise _Expected(form)
    return [{**x, "state": _numbers(x.get("state")), "t_end": _positive(x.get("t_end"))} for x in v]


def _orbit_starts(v: Any) -> list[dict[str, Any]]:
    """``[{state = [...], t_end = T, bounds = {NAME = B}}, ...]``: periodic families from simulations."""
    form = "a list of {state = [Y1, ...], t_end = T, bounds = {NAME = B}} tables"
    out = _simulated_orbits(v, form, ("bounds",)) if v != [] else []
    for x in out:
        bounds = x.setdefault("bounds", {})
        if not isinstance(bounds, dict) or not all(is_number(b) and b > 0 for b in bounds.values()):
            raise _Expected(form)
    return out


def _hybrid_starts(v: Any) -> list[dict[str, Any]]:
    """``{state = [...], t_end = T}`` or a list of them: the simulations that detect the signatures."""
    return _simulated_orbits(v, "{state = [Y1, ...], t_end = T} or a list of such tables", ())


def _state_bounds(v: Any) -> dict[str, float]:
    if not isinstance(v, dict) or not all(is_number(b) and b > 0 for b in v.values()):
        raise _Expected("a table {NAME = B} of positive bounds")
    return {k: float(b) for k, b in v.items()}


def _scale(v: Any) -> str | float:
    if v == "deg" or (is_number(v) and v != 0):
        return v if isinstance(v, str) else float(v)
    raise _Expected('"deg" or a non-zero number')


def _deadband(v: Any) -> bool | float:
    if isinstance(v, bool) or (is_number(v) and v > 0):
        return v if isinstance(v, bool) else float(v)
    raise _Expected("true (the model's delta) or a half-width in radians")


def _table(v: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise _Expected("a table")
    return v


def _tables(v: Any) -> list[dict[str, Any]]:
    if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
        raise _Expected("an array of tables ([[...]])")
    return v


@dataclass(frozen=True)
class Key:
    """One key of a table: its check, whether it is required, its default and its documentation."""

    check: Callable[[Any], Any]
    doc: str
    required: bool = False
    default: Any = None


TOP = {
    "title": Key(_string, "figure and summary title"),
    "model": Key(_string, "built-in model name or path/to/file.py:function", required=True),
    "params": Key(_table, "parameter overrides; NAME_deg = angle in degrees", default={}),
    "analysis": Key(_tables, "the analyses, [[analysis]] tables", required=True),
    "panel": Key(_tables, "the figure's panels, [[panel]] tables", default=[]),
    "figure": Key(_table, "figure options", default={}),
}
COMMON = {
    "id": Key(_string, "unique name of the analysis", required=True),
    "kind": Key(
        _string,
        "profile | modes | sweep | map | continuation | curve | unsafe | simulate | classification "
        "| segmented",
        required=True,
    ),
    "params": Key(_table, "overrides for this analysis only", default={}),
}
STATE = Key(_numbers, "equilibrium to linearise about (default: the origin)")
SETTINGS = Key(_table, "continuation Settings fields (ds, ds_max, max_steps, ...)", default={})


def _source(what: str) -> Key:
    """The required key naming the earlier analysis an analysis builds on."""
    return Key(_string, f"id of {what}", required=True)


HYBRID_START = (
    "{state, t_end}: the event-driven simulation whose periodic orbit after t_end gives the signature "
    "and the start of a family (or a list of them)"
)
KINDS: dict[str, dict[str, Key]] = {
    "profile": {
        "K": Key(_number, "out-of-deadband stiffness", default=1.0),
        "d": Key(_number, "deadband half-width", default=2.0),
        "e": Key(_numbers, "edge sharpness values", default=[2.0, 1.0, 0.01]),
        "range": Key(_range, "alpha range (default +-3 d)"),
        "quantity": Key(
            _profile_quantity,
            "moment: M(alpha) for each e | slope-at-zero: M'(0) = K sigma(e/d) against e/d",
            default="moment",
        ),
        "ratio_range": Key(_range, "slope-at-zero: [LO, HI] of e/d (log-spaced)", default=(1e-3, 1e-1)),
    },
    "modes": {"state": STATE},
    "sweep": {
        "param": Key(_string, "the swept parameter", required=True),
        "range": Key(_range, "[LO, HI]", required=True),
        "n": Key(_positive_int, "number of values", default=101),
        "state": STATE,
    },
    "map": {
        "x": Key(_string, "horizontal parameter", required=True),
        "x_range": Key(_range, "[LO, HI] of x", required=True),
        "y": Key(_string, "vertical parameter", required=True),
        "y_range": Key(_range, "[LO, HI] of y", required=True),
        "n": Key(_grid, "grid [NX, NY]", default=(41, 41)),
        "state": STATE,
        "model": Key(_string, "the map's own model (default: the problem's), e.g. its linear variant"),
    },
    "continuation": {
        "param": Key(_string, "the continued parameter", required=True),
        "model": Key(_string, "the analysis's own model (default: the problem's); its curves use it too"),
        "range": Key(_range, "[LO, HI]; followed both ways from the start value", required=True),
        "start": Key(_starts, "start guess(es) of the state, refined by Newton (default: origin)"),
        "marks": Key(_numbers, "values of param labelled UZ on every branch", default=[]),
        "period_marks": Key(_numbers, "periodic: periods labelled UZ on every family of cycles", default=[]),
        "switch": Key(_boolean, "switch branches at BP", default=True),
        "periodic": Key(_boolean, "follow periodic orbits from every HB", default=False),
        "switch_cycles": Key(
            _boolean,
            "periodic: also the families crossing them at branch points of cycles (BPC)",
            default=True,
        ),
        "period_doubling": Key(
            _boolean, "periodic: also the period-doubled families born at their PD points", default=False
        ),
        "ntst": Key(_positive_int, "periodic: collocation mesh intervals to start with", default=40),
        "mesh_tol": Key(
            _non_negative,
            "periodic: estimated orbit error (relative to each state's range) the meshes are adapted to; "
            "0 keeps ntst fixed",
            default=1e-6,
        ),
        "ncol": Key(_positive_int, "periodic: Gauss collocation points per interval", default=4),
        "periodic_start": Key(
            _orbit_starts,
            "periodic: also the family through the orbit a simulation settles on, {state, t_end, bounds}",
            default=[],
        ),
        "orbit_bounds": Key(
            _state_bounds,
            "periodic: a family ends on the orbit whose max |NAME| is B (located), {NAME = B}",
            default={},
        ),
        "mirror": Key(
            _boolean, "also the mirror image of an off-origin start (Z2-symmetric models)", default=True
        ),
        "scale": Key(_scale_name, "linear | log: the scale param is continued on", default="linear"),
        "state_bound": Key(_positive, "a branch ends where a state reaches +-state_bound (none)"),
        "monodromy": Key(
            _boolean,
            "periodic: the multipliers of every periodic special point again from the monodromy matrix "
            "of a time integration (monodromy.json)",
            default=False,
        ),
        "settings": SETTINGS,
    },
    "simulate": {
        "start": Key(_numbers, "initial state", required=True),
        "t_end": Key(_positive, "final time (the model's time unit)", required=True),
        "n": Key(_positive_int, "output samples over [transient, t_end]", default=4001),
        "section": Key(_section, "Poincare section {state, value, direction (+1, -1 or 0)}"),
        "method": Key(
            _method, "integrator: Radau, BDF, LSODA, RK45, DOP853, cvodes, cvodes-bdf", default="Radau"
        ),
        "rtol": Key(_positive, "relative tolerance", default=1e-9),
        "atol": Key(_positive, "absolute tolerance", default=1e-12),
        "transient": Key(_non_negative, "samples and section crossings kept from this time on", default=0.0),
        "grid_step": Key(
            _positive, "cvodes methods: output grid on which crossings are located", default=0.02
        ),
        "lyapunov": Key(
            _boolean,
            "largest Lyapunov exponent after the transient (the run on CVODES); with a section, the motion",
            default=False,
        ),
        "lyapunov_interval": Key(_positive, "renormalisation interval of the Lyapunov exponent", default=1.0),
    },
    "classification": {
        "simulation": Key(
            _string,
            "id of an earlier simulate analysis with a section and lyapunov = true: the run repeated",
            required=True,
        ),
        "param": Key(_string, "the parameter varied (the simulation's other parameters kept)", required=True),
        "values": Key(_numbers, "its values, one simulation each, each motion classified", required=True),
    },
    "curve": {
        "source": _source("the continuation analysis whose special points are continued"),
        "points": Key(
            _curve_points,
            "types of special point to continue: HB, LP, BP, LPC, PD, NS, HOM",
            default=["HB", "LP"],
        ),
        "second": Key(_string, "the second free parameter", required=True),
        "second_range": Key(_range, "[LO, HI] of the second parameter", required=True),
        "range": Key(_range, "[LO, HI] of the first parameter (default: the source's range)"),
        "scales": Key(_scale_pair, "scales of the two parameters", default=["linear", "linear"]),
        "marks": Key(_numbers, "values of the second parameter labelled UZ", default=[]),
        "within": Key(_range, "[LO, HI]: continue only the points whose first parameter lies in it"),
        "adapt_every": Key(
            _index,
            "LPC and HOM curves: steps between mesh adaptations (0: fixed), LPC's to the source's mesh_tol",
            default=0,
        ),
        "settings": SETTINGS,
    },
    "segmented": {
        "param": Key(_string, "the continued parameter", required=True),
        "range": Key(_range, "[LO, HI]; each family followed both ways from its start orbit", required=True),
        "start": Key(_hybrid_starts, HYBRID_START, required=True),
        "switch": Key(
            _boolean,
            "also the families past each grazing where a segment vanishes, with the new signature",
            default=True,
        ),
        "intervals": Key(_positive_int, "collocation mesh intervals per segment", default=20),
        "ncol": Key(_positive_int, "Gauss collocation points per interval", default=4),
        "settings": SETTINGS,
    },
    "unsafe": {
        "source": _source(
            "the continuation analysis (periodic = true) whose diagram is computed at each value"
        ),
        "second": Key(_string, "the second parameter, fixed on each diagram", required=True),
        "values": Key(_numbers, "its values, one diagram each (or second_range with n)", default=[]),
        "second_range": Key(_range, "[LO, HI] of the second parameter, n values evenly spaced"),
        "n": Key(_positive_int, "with second_range: the number of values", default=11),
        "amplitude": Key(
            _string, "the state whose max |.| over a cycle is its amplitude (default: the first)"
        ),
        "curves": Key(
            _names,
            "earlier curve analyses in (param, second) whose curves the region's edges follow",
            default=[],
        ),
        "trace": Key(
            _boolean,
            "continue in (param, second), over the values' span, every special point that ends an "
            "unsafe interval of the source's own diagram, and draw the edges along those curves too",
            default=False,
        ),
    },
}
PANEL = {
    "analysis": Key(_names, "analysis id, or list of ids", required=True),
    "plot": Key(_string, "what to draw (see PLOTS)"),
    "x": Key(_string, "horizontal variable (bifurcation: default the continued parameter)"),
    "y": Key(_string, "vertical variable: state, max_NAME, min_NAME or parameter"),
    "scale": Key(_scale, 'bifurcation: factor on y ("deg": radians shown in degrees)'),
    "x_scale": Key(_scale, "factor on x (bifurcation, frequency-damping)"),
    "deadband": Key(_deadband, "bifurcation: draw +-delta (true) or +-value (rad) as dash-dot lines"),
    "mode": Key(
        _mode, "mode-shape: a mode's index (0 = lowest frequency) or, from a sweep, its name", default=0
    ),
    "at": Key(_number, "mode-shape from a sweep: the swept parameter's value"),
    "modes": Key(_names, "frequency-damping: the modes shown, by name (default: all)"),
    "frequency": Key(
        _frequency, 'frequency-damping: "modulus" (|lambda|, Eq. 15) or "imaginary"', default="modulus"
    ),
    "x_label": Key(_string, "label of the x axis"),
    "frequency_unit": Key(_string, "frequency-damping: unit of the frequency axis", default="rad/s"),
    "title": Key(_string, "panel title"),
    "log": Key(_log_axes, 'logarithmic axes: "x", "y" or "xy"', default=""),
    "special": Key(_names, "orbits: the types of special point whose cycles are drawn", default=["UZ"]),
    "xlim": Key(_range, "[LO, HI] of the x axis"),
    "ylim": Key(_range, "[LO, HI] of the y axis"),
}
FIGURE = {
    "title": Key(_string, "figure title (default: the problem's title)"),
    "size": Key(_size, "[WIDTH, HEIGHT] in inches"),
    "columns": Key(_positive_int, "panels per row (default: up to 3)"),
    "dpi": Key(_positive_int, "resolution of the PNG", default=150),
}


def check_table(table: Mapping[str, Any], keys: Mapping[str, Key], where: str) -> dict[str, Any]:
    """``table`` checked against ``keys``: defaults filled in, each value normalised.

    Raises :class:`InputError` ``"WHERE.KEY: ..."`` for an unknown or missing key or a bad value.
    """
    unknown = [k for k in table if k not in keys]
    if unknown:
        raise InputError(f"{where}.{unknown[0]}: unknown key (expected one of: {', '.join(keys)})")
    out: dict[str, Any] = {}
    for name, key in keys.items():
        if name not in table:
            if key.required:
                raise InputError(f"{where}: missing key {name!r} ({key.doc})")
            out[name] = key.default
            continue
        try:
            out[name] = key.check(table[name])
        except _Expected as exc:
            raise InputError(f"{where}.{name}: expected {exc}, got {short(table[name])}") from None
    return out


def short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


# ---- plots -----------------------------------------------------------------------------------------

PLOTS: dict[str, tuple[str, ...]] = {  # plot name -> analysis kinds it draws
    "profile": ("profile",),
    "bifurcation": ("continuation", "curve", "segmented", "map", "unsafe"),  # map, unsafe: shaded beneath
    "frequency-damping": ("sweep",),
    "root-locus": ("sweep",),
    "damping": ("sweep",),
    "map": ("map",),
    "mode-shape": ("modes", "sweep"),
    "orbits": ("continuation",),
    "time-history": ("simulate",),
    "phase-plane": ("simulate",),
    "poincare": ("simulate",),
    "motions": ("classification",),
}
DEFAULT_PLOT = {"profile": "profile", "continuation": "bifurcation", "curve": "bifurcation",
                "sweep": "frequency-damping", "map": "map", "modes": "mode-shape",
                "simulate": "time-history", "classification": "motions", "unsafe": "bifurcation",
                "segmented": "bifurcation"}  # fmt: skip
BRANCH_KINDS = ("continuation", "curve", "segmented")  # the analyses whose result is a list of Branch
PIECEWISE_KINDS = ("segmented", "profile")  # the analyses of a piecewise-smooth model (profile: none)


def _default_text(value: Any) -> str:
    if value in (None, {}, []):
        return ""
    if isinstance(value, bool):
        return f" [default {str(value).lower()}]"
    return f" [default {list(value) if isinstance(value, tuple) else value}]"


def schema_help() -> str:
    """The problem-file schema as text (for ``flutter-track run --help``), from the tables above."""
    lines = ["problem file keys (TOML):"]
    sections = [("top level", TOP), ("[[analysis]], every kind", COMMON)]
    sections += [(f'[[analysis]] kind = "{k}"', keys) for k, keys in KINDS.items()]
    sections += [("[[panel]]", PANEL), ("[figure]", FIGURE)]
    for title, keys in sections:
        lines.append(f"  {title}:")
        for name, key in keys.items():
            extra = " (required)" if key.required else _default_text(key.default)
            lines.append(f"    {name:<10} {key.doc}{extra}")
    plots = ", ".join(f"{p} ({'/'.join(k)})" for p, k in PLOTS.items())
    lines.append(f"  panel plots: {plots}")
    return "\n".join(lines)
