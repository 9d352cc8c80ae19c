"""The golden regression suite's machinery: each problem file run at the reduced resolution of
``reduced.toml``, its results reduced to points, and those points compared with ``goldens/NAME.json``.

A *point* is ``{"type", "values": {name: number}, "tol": {"rel", "abs"}, "why"}``: a special point of
a branch (its continued parameters, ``period``, ``omega`` where present, and ``norm``, the state's
2-norm, or on a branch of cycles ``amplitude``, the 2-norm of max - min), or a fact of another
analysis (a sweep's crossings and spectrum range, a map's boundaries, a simulation's ranges,
crossings and exponent, a profile's extremes, a classification's exponents, a monodromy check's
multipliers; not the kind of a simulated motion, which a reduced run has often not settled to). Points
are grouped by analysis and branch kind, each group with its count of branches. A value matches when
``|new - golden| <= abs + rel |golden|``. Points are matched by type and nearest values, never by
order; what differs is reported in one message: a changed count, a missing, extra or moved point.
A point located again on a finer mesh has its parameters to twice the change that made and its
orbit's values (``period``, ``amplitude``, ...) to ``orbit_rel``, twice the relative change of its
orbit; a tolerance's ``ignore`` lists values not compared (a collapsing family's end amplitude).
The summary's ``commit`` and everything else not reduced to a point are ignored.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from support import PROBLEMS, ROOT

from flutter_casadi.studies.problem_file import load_problem_file
from flutter_casadi.studies.run import run_problem
from flutter_casadi.studies.schema import BRANCH_KINDS

HERE = Path(__file__).resolve().parent
REDUCED = HERE / "reduced.toml"
GOLDENS = HERE / "goldens"
REFRESH = "python tests/golden/refresh.py"
CYCLES = ("periodic", "LPC", "PD", "NS", "HOM")  # branch kinds whose points are orbits
ORBIT_VALUES = ("period", "omega", "amplitude", "norm")  # a point's values that are not parameters

Point = dict[str, Any]
Groups = dict[str, dict[str, Any]]  # "analysis/kind" -> {"branches": n, "points": [Point]}


def reductions() -> dict[str, Any]:
    """``reduced.toml``: ``{"tolerance": {...}, NAME: {"analysis": {id: {key: value}}, "slow", "why"}}``."""
    return tomllib.loads(REDUCED.read_text())


def problem_names() -> list[str]:
    return sorted(p.stem for p in PROBLEMS.glob("*.toml"))


def run_reduced(name: str, out_dir: Path) -> tuple[dict[str, Any], Path]:
    """Run ``problems/NAME.toml`` with its reduction into ``out_dir`` (no figure); the summary."""
    reduction = reductions()[name]
    problem = load_problem_file(PROBLEMS / f"{name}.toml", reduction.get("analysis"))
    run_problem(dataclasses.replace(problem, panels=[]), out_dir)
    return json.loads((out_dir / "summary.json").read_text()), out_dir


# ---- results as points ------------------------------------------------------------------------------


def tolerance(name: str, group: str, type: str) -> dict[str, Any]:
    """The tolerance of a point: the first of ``KIND/TYPE``, ``KIND``, ``default`` in the problem's
    ``tolerance`` table of reduced.toml, then in the file's top-level one (KIND: the branch or
    analysis kind)."""
    table = reductions()
    kind = group.split("/", 1)[1]
    for scope in (table[name].get("tolerance", {}), table["tolerance"]):
        for key in (f"{kind}/{type}", kind, "default"):
            if key in scope:
                return dict(scope[key])
    raise KeyError("reduced.toml: no [tolerance] default")


def golden_of(name: str, summary: Mapping[str, Any], out_dir: Path) -> dict[str, Any]:
    """The golden record of a run: its groups of points, each point with its tolerance."""
    groups = points_of(summary, out_dir)
    for group, record in groups.items():
        for point in record["points"]:
            tol = tolerance(name, group, point["type"])
            point["why"] = tol.pop("why", "")
            for key in tol.pop("ignore", ()):
                point["values"].pop(key, None)
            error, orbit_error = point.pop("error", None), point.pop("orbit_error", None)
            if error:  # located again on a finer mesh: the parameter is accurate to that change
                tol["abs"] = max(tol.get("abs", 0.0), 2 * abs(error))
                point["why"] += f"; abs at least twice the refinement's change {abs(error):.1e}"
            point["tol"] = {"rel": tol.get("rel", 0.0), "abs": tol.get("abs", 0.0)}
            if orbit_error:  # and its orbit to the relative change of its period and size
                point["tol"]["orbit_rel"] = max(point["tol"]["rel"], 2 * orbit_error)
                point["why"] += f"; its orbit's values to twice its relative change {orbit_error:.1e}"
    return {
        "problem": name,
        "reduced": reductions()[name].get("analysis", {}),
        "refresh": f"{REFRESH} {name}",
        "match": "|new - golden| <= abs + rel |golden| for every value; points matched by type and nearest",
        "groups": groups,
    }


def points_of(summary: Mapping[str, Any], out_dir: Path) -> Groups:
    """Every branch's special points and every other analysis's facts, grouped ``analysis/kind``."""
    groups: Groups = {}
    for b in summary["branches"]:
        group = groups.setdefault(f"{b.get('analysis')}/{b['kind']}", {"branches": 0, "points": []})
        group["branches"] += 1
        group["points"] += [_special(b, sp) for sp in b["special_points"]]
    for a in summary.get("analyses", []):
        if "monodromy" in a:
            records = json.loads((out_dir / a["monodromy"]).read_text())[a["id"]]
            groups[f"{a['id']}/monodromy"] = {"branches": 0, "points": [_monodromy(a, r) for r in records]}
        if a["kind"] in BRANCH_KINDS:
            continue
        arrays = dict(np.load(out_dir / a["arrays"])) if "arrays" in a else {}
        points = [p for p in _FACTS[a["kind"]](a, arrays) if p["values"] or p["type"]]
        groups[f"{a['id']}/{a['kind']}"] = {"branches": 0, "points": points}
    for group in groups.values():
        group["points"].sort(key=lambda p: (p["type"], sorted(p["values"].items())))
    return groups


def _values(**values: Any) -> dict[str, float]:
    return {k: float(v) for k, v in values.items() if v is not None and math.isfinite(float(v))}


def _special(branch: Mapping[str, Any], sp: Mapping[str, Any]) -> Point:
    values = {p: sp["params"].get(p) for p in branch["parameters"]}
    values |= {k: sp.get(k) for k in ("period", "omega")}
    if branch["kind"] in CYCLES and "max" in sp:
        spread = np.subtract(sp["max"], sp["min"], dtype=float)
        values["amplitude"] = float(np.linalg.norm(np.nan_to_num(spread)))
    elif sp.get("state"):
        values["norm"] = float(np.linalg.norm(np.nan_to_num(np.array(sp["state"], dtype=float))))
    point = {"type": sp["type"], "values": _values(**values)}
    for key in ("error", "orbit_error"):
        if sp.get(key):
            point[key] = float(sp[key])
    return point


def _extremes(arrays: Mapping[str, np.ndarray], names: list[str]) -> dict[str, float]:
    out = {}
    for name in names:
        a = np.abs(arrays[name]) if np.iscomplexobj(arrays[name]) else np.asarray(arrays[name], float)
        a = a[np.isfinite(a)]
        if a.size:
            out |= {f"min {name}": a.min(), f"max {name}": a.max()}
    return _values(**out)


def _profile(a: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> list[Point]:
    return [{"type": "profile", "values": _extremes(arrays, sorted(arrays))}]


def _sweep(a: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> list[Point]:
    param = a["param"]
    crossings = [
        {
            "type": f"crossing {c['type']} {c['mode']}",
            "values": _values(**{param: c["value"]}, omega=c["omega"]),
        }
        for c in a["crossings"]
    ]
    return [*crossings, {"type": "spectrum", "values": _extremes(arrays, ["frequency", "damping"])}]


def _map(a: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> list[Point]:
    points = []
    for k, b in enumerate(a["boundaries"]):
        x, y = arrays[f"boundary{k}_x"], arrays[f"boundary{k}_y"]
        values = _values(n_points=b["n_points"], mean_x=np.mean(x), mean_y=np.mean(y))
        points.append({"type": f"boundary {b['type']}", "values": values})
    codes, counts = np.unique(arrays["codes"], return_counts=True)
    cells = _values(**{f"cells {c}": n for c, n in zip(codes, counts, strict=True)})
    return [*points, {"type": "grid", "values": cells}]


def _modes(a: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> list[Point]:
    return [{"type": "eigenvalue", "values": _values(re=re, im=im)} for re, im in a["eigenvalues"]]


def _simulate(a: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> list[Point]:
    states = list(a["final_state"])
    motion = a.get("motion") or {}
    values = _extremes(arrays, states) | _values(crossings=a["n_crossings"], exponent=motion.get("exponent"))
    return [{"type": "simulation", "values": values}]  # the kind: often unsettled in a reduced run


def _classification(a: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> list[Point]:
    param = a["param"]
    return [
        {"type": "motion", "values": _values(**{param: m[param]}, exponent=m["exponent"])}
        for m in a["motions"]
    ]


def _monodromy(a: Mapping[str, Any], r: Mapping[str, Any]) -> Point:
    """A periodic special point's integrated multipliers: the trivial one, the largest other modulus."""
    values = _values(**{a["param"]: r[a["param"]]}, trivial_re=r["trivial"][0], trivial_im=r["trivial"][1])
    return {
        "type": f"monodromy {r['type']}",
        "values": values | _values(largest=r["largest_other_moduli"][0]),
    }


def _unsafe(a: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> list[Point]:
    """Per slice of the region: its unsafe intervals' ends and the outer and linear boundaries."""
    points = []
    for s in a["slices"]:
        ends = {f"end {k}": x for k, x in enumerate(x for interval in s["intervals"] for x in interval)}
        values = _values(**{a["second"]: s["value"]}, outer=s["outer"], linear=s["linear"], **ends)
        points.append({"type": f"slice {len(s['intervals'])} intervals", "values": values})
    return points


_FACTS = {"profile": _profile, "sweep": _sweep, "map": _map, "modes": _modes, "simulate": _simulate,
          "classification": _classification, "unsafe": _unsafe}  # fmt: skip


# ---- comparison -------------------------------------------------------------------------------------


def _distance(golden: Point, new: Point) -> float:
    """The largest ``|new - golden| / (abs + rel |golden|)`` over the golden's values (inf if one is
    missing): at most 1 is a match."""
    tol, worst = golden["tol"], 0.0
    for key, g in golden["values"].items():
        if key not in new["values"]:
            return math.inf
        allowed = _allowed(tol, key, g)
        diff = abs(new["values"][key] - g)
        worst = max(worst, diff / allowed if allowed > 0 else (0.0 if diff == 0 else math.inf))
    return worst


def _allowed(tol: Mapping[str, float], key: str, g: float) -> float:
    """``abs + rel |g|``, with ``orbit_rel`` for the orbit's values where the point has it."""
    rel = tol.get("orbit_rel", tol["rel"]) if key in ORBIT_VALUES else tol["rel"]
    return tol["abs"] + rel * abs(g)


def _show(values: Mapping[str, float]) -> str:
    return ", ".join(f"{k}={v:.10g}" for k, v in values.items())


def differences(golden: Mapping[str, Any], new: Groups) -> list[str]:
    """What differs between a golden record and a run's groups, one line each (empty: no drift)."""
    lines = []
    old = golden["groups"]
    for group in sorted(set(old) - set(new)):
        lines.append(
            f"{group}: missing ({old[group]['branches']} branches, {len(old[group]['points'])} points)"
        )
    for group in sorted(set(new) - set(old)):
        lines.append(
            f"{group}: extra ({new[group]['branches']} branches, {len(new[group]['points'])} points)"
        )
    for group in sorted(set(old) & set(new)):
        if old[group]["branches"] != new[group]["branches"]:
            lines.append(f"{group}: {new[group]['branches']} branches, golden {old[group]['branches']}")
        lines += [f"{group} {line}" for line in _match(old[group]["points"], new[group]["points"])]
    return lines


def _count(group: Mapping[str, Any]) -> str:
    return f"{group['branches']} branches, {len(group['points'])} points"


def _match(golden: list[Point], new: list[Point]) -> list[str]:
    """Pair points of one type nearest first; a golden point with no new one within tolerance is
    moved (if one of its type is left, the nearest) or missing; a new point left over is extra."""
    lines = []
    for type in sorted({p["type"] for p in golden} | {p["type"] for p in new}):
        g = [p for p in golden if p["type"] == type]
        n = [p for p in new if p["type"] == type]
        pairs = sorted((_distance(a, b), i, j) for i, a in enumerate(g) for j, b in enumerate(n))
        left_g, left_n = set(range(len(g))), set(range(len(n)))
        for d, i, j in pairs:  # within tolerance first, then the nearest of what is left
            if i in left_g and j in left_n and d <= 1.0:
                left_g.discard(i), left_n.discard(j)
        for _, i, j in pairs:
            if i in left_g and j in left_n:
                left_g.discard(i), left_n.discard(j)
                lines.append(f"{type} moved: {_moved(g[i], n[j])}")
        lines += [f"{type} missing: {_show(g[i]['values'])}" for i in sorted(left_g)]
        lines += [f"{type} extra: {_show(n[j]['values'])}" for j in sorted(left_n)]
    return lines


def _moved(golden: Point, new: Point) -> str:
    tol, parts = golden["tol"], []
    for key, g in golden["values"].items():
        v = new["values"].get(key)
        if v is None:
            parts.append(f"{key} {g:.10g} -> absent")
        elif abs(v - g) > _allowed(tol, key, g):
            parts.append(f"{key} {g:.10g} -> {v:.10g} (tol {_allowed(tol, key, g):.2g})")
    return ", ".join(parts)


def golden_path(name: str) -> Path:
    return GOLDENS / f"{name}.json"


def read_golden(name: str) -> dict[str, Any]:
    path = golden_path(name)
    if not path.is_file():
        raise FileNotFoundError(f"no golden {path.relative_to(ROOT)}: write it with {REFRESH} {name}")
    return json.loads(path.read_text())


def write_golden(name: str, record: Mapping[str, Any]) -> Path:
    """Write ``goldens/NAME.json``, one point a line (so that a refresh's diff reads point by point)."""
    GOLDENS.mkdir(exist_ok=True)
    head = {k: v for k, v in record.items() if k != "groups"}
    lines = ["{", *(f" {json.dumps(k)}: {json.dumps(v)}," for k, v in head.items()), ' "groups": {']
    for k, (group, g) in enumerate(record["groups"].items()):
        points = ",\n".join(f"   {json.dumps(p)}" for p in g["points"])
        lines.append(f'  {json.dumps(group)}: {{"branches": {g["branches"]}, "points": [\n{points}\n  ]}}')
        lines[-1] += "," if k < len(record["groups"]) - 1 else ""
    path = golden_path(name)
    path.write_text("\n".join([*lines, " }", "}"]) + "\n")
    assert json.loads(path.read_text()) == json.loads(json.dumps(record))
    return path
