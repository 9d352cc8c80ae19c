"""The demo regression suite: standard problems of the field (AUTO-07p's demos, textbook systems) run
through the command line with default numerical settings, against their published values
(``reference.toml``, each value with its source; :mod:`compare` matches them)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from demos import compare

HERE = Path(__file__).resolve().parent
REFERENCE = tomllib.loads((HERE / "reference.toml").read_text())


@pytest.mark.parametrize("name", list(REFERENCE))  # all in the quick suite (lor the longest, about a minute)
def test_demo_reproduces_its_published_values(name, cli, tmp_path, monkeypatch):
    problem = REFERENCE[name]
    monkeypatch.chdir(HERE)  # the runs name their model files relative to tests/demos
    for run in problem["runs"]:
        result = cli(*run["args"], "-o", tmp_path / f"{name}__{run['id']}")
        assert result.code == 0, result.err
    failures = []
    for point in problem["points"]:
        res = compare.best_over_runs(tmp_path, name, problem, point, diagnostic=False)
        if not (res and res.get("found") and res.get("ok")):
            failures.append(compare.line(point, res or {"found": False, "why": "no run"}, False))
    assert not failures, "\n".join(failures)
