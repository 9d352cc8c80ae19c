"""Every documented command runs: each ``flutter-track`` command of a README.md code block and of
the examples of ``flutter-track --help`` and every ``flutter-track COMMAND --help``.

The commands are read from the documents themselves (lines starting ``flutter-track`` or
``$ flutter-track``, joined over trailing backslashes; of an install line ``pip install ... &&
flutter-track ...`` only the command), so a new example is run as soon as it is written: in the quick
suite, unless it is listed in :data:`SLOW`. Each runs in bash from a directory holding ``problems/``
(the repository's), the model files the examples name (``my_model.py``, and ``my_models.py`` from
README's own code block) and a ``flutter-track`` on PATH that runs this checkout; it must exit 0
without a traceback and write the results it names.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from support import MODELS, ROOT

from flutter_casadi.cli.parser import build_parser

README = ROOT / "README.md"
SCHEDULER = "tcp://10.0.0.5:8786"  # the help's example address: a local Dask scheduler stands in
SLOW = {  # minutes each (full-resolution problem files, studies of several jobs)
    "flutter-track run problems/fig09.toml        # install; reproduce paper figure 9 into results/fig09/",
    "flutter-track run problems/deadband_fig09.toml -o results/deadband_fig09",
    "flutter-track study problems/fig10.toml --over K_psi=0.25:0.35:11 --workers 2",
    "flutter-track study problems/fig09.toml --over K_psi=0.2,0.3,0.4 --workers 2",
    "flutter-track study problems/fig10.toml --over delta_deg=0.05,0.1 --over K_psi=0.25:0.35:3",
    f"flutter-track study problems/fig09.toml --over K_psi=0.2,0.3 --scheduler {SCHEDULER}",
}


def commands_in(text: str) -> list[str]:
    """The ``flutter-track`` commands of ``text``: lines joined over trailing backslashes, a ``$``
    prompt dropped, of ``pip install ... && flutter-track ...`` the part from ``flutter-track``."""
    joined, pending = [], ""
    for line in text.splitlines():
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1].strip() + " "
            continue
        joined.append((pending + line.strip()) if pending else line.strip())
        pending = ""
    found = []
    for line in joined:
        line = line.removeprefix("$ ")
        if line.startswith("pip install") and "&& flutter-track " in line:
            line = line[line.index("flutter-track ") :]
        if line.startswith("flutter-track "):
            found.append(line)
    return found


def readme_blocks() -> list[tuple[str, str]]:
    """``(language, body)`` of every fenced code block of README.md."""
    return re.findall(r"^```(\w*)\n(.*?)^```", README.read_text(), re.S | re.M)


def help_texts() -> list[str]:
    """What ``flutter-track --help`` and each ``flutter-track COMMAND --help`` print."""
    parser = build_parser()
    (commands,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return [parser.format_help(), *(p.format_help() for p in commands.choices.values())]


def documented() -> list[str]:
    """Every documented command, once, in document order (README first)."""
    found = [c for _, body in readme_blocks() for c in commands_in(body)]
    found += [c for text in help_texts() for c in commands_in(text)]
    return list(dict.fromkeys(found))


def test_the_documents_have_commands_and_every_slow_one_is_documented():
    found = documented()
    assert len(found) >= 12  # README's and every command's examples
    assert sorted(SLOW - set(found)) == [], "SLOW lists commands no document has"
    text = "$ flutter-track a \\\n    --b 1\npip install x && flutter-track c\nflutter-trackz"
    assert commands_in(text) == ["flutter-track a --b 1", "flutter-track c"]


@pytest.fixture(scope="module")
def scheduler():
    """The address of a local Dask scheduler with two workers (for the --scheduler example)."""
    distributed = pytest.importorskip("distributed")
    import logging

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, dashboard_address=None, silence_logs=logging.ERROR
    ) as cluster:
        yield cluster.scheduler_address


@pytest.fixture
def where(tmp_path):
    """A directory to run documented commands in, and the environment that finds flutter-track."""
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    (tmp_path / "my_model.py").write_text((MODELS / "normal_forms.py").read_text() + "\n\nbuild = hopf\n")
    (python,) = [body for lang, body in readme_blocks() if lang == "python" and "def brusselator" in body]
    (tmp_path / "my_models.py").write_text(python)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    shim = bin_dir / "flutter-track"
    shim.write_text(f'#!/bin/sh\nexec {shlex.quote(sys.executable)} -m flutter_casadi.cli "$@"\n')
    shim.chmod(0o755)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}"}
    env.pop("CI", None)  # stderr is a pipe: no progress either way
    return tmp_path, env


def outputs(command: str) -> list[Path]:
    """The results a command names: ``-o DIR``'s summary, ``run``'s and ``study``'s default directory."""
    words = shlex.split(command.split("#")[0].split("&&")[0])
    if "-o" in words:
        out = Path(words[words.index("-o") + 1])
        return [out / "summary.json"] if words[1] in ("map", "continue", "run", "study") else [out]
    if words[1] == "run":
        return [Path("results") / Path(words[2]).stem / "summary.json"]
    if words[1] == "study":
        return [Path("results") / f"{Path(words[2]).stem}-study" / "summary.json"]
    return []


def _case(command: str):
    marks = [pytest.mark.slow] if command in SLOW else []
    if "make -C" in command and not (shutil.which("make") and shutil.which("cc")):
        marks.append(pytest.mark.skip(reason="needs make and cc"))
    return pytest.param(command, marks=marks, id=command[len("flutter-track ") :][:80])


@pytest.mark.parametrize("command", [_case(c) for c in documented()])
def test_documented_command_runs(where, command, request):
    cwd, env = where
    line = command
    if SCHEDULER in command:
        line = command.replace(SCHEDULER, request.getfixturevalue("scheduler"))
    run = subprocess.run(["bash", "-c", line], capture_output=True, text=True, cwd=cwd, env=env, timeout=3600)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr and "flutter-track: " not in run.stderr, run.stderr
    for path in outputs(command):
        assert (cwd / path).exists(), path
        if path.name == "summary.json" and "study" in command:
            jobs = json.loads((cwd / path).read_text())["jobs"]
            assert jobs and all(j["status"] == "ok" for j in jobs), jobs
    if command.startswith("flutter-track continue basic --set K_psi=0.3"):
        assert_output_as_in_readme(command, run.stdout)


def assert_output_as_in_readme(command: str, out: str) -> None:
    """README's console block shows the command's output, columns cut at ``...``: every shown row
    is printed (its values before the cut, and its omega)."""
    (body,) = [body for lang, body in readme_blocks() if lang == "console" and command in body]
    shown = body.splitlines()[1:]
    lines = out.splitlines()
    assert lines[0] == shown[0]
    for row in shown[1:]:
        head = row.split("...")[0].split()
        match = [line for line in lines if line.split()[: len(head)] == head]
        assert match, row
        omega = re.findall(r"omega=\S+", row)
        assert all(o in match[0] for o in omega), (row, match[0])
