"""The project's exceptions, and :func:`parsed_file`: a user's file read with its faults as
:class:`InputError`. The CLI turns any :class:`FlutterError` into a one-line message."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")


class FlutterError(Exception):
    """Base of every error that is the user's input or a computation's honest failure."""


class InputError(FlutterError, ValueError):
    """Malformed or impossible input: an unknown name, a bad value, an empty range, a bad file."""


class ModelError(InputError):
    """A model is malformed, or a parameter or state name is unknown."""


class ConvergenceError(FlutterError):
    """A solver did not converge (a start guess, a corrector, a defining system)."""


class SingularSolutionError(ConvergenceError):
    """Newton reached a residual at rounding level whose step does not converge: the system is
    numerically singular at its solution (a defining system at a degenerate point)."""


class ToleranceError(ConvergenceError):
    """A point cannot be brought within an accuracy its branch must meet (a homoclinic curve whose
    error would need a longer period than it may take): the branch ends before it."""


def one_line(exc: BaseException, typed: bool = False) -> str:
    """An exception's message on one line (its type's name if it has none); with ``typed``, one not
    of this project is prefixed by its type's name (a fault, not the user's input)."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return f"{type(exc).__name__}: {text}" if typed and not isinstance(exc, FlutterError) else text


def parsed_file(
    path: Path, parse: Callable[[str], T], invalid: type[Exception], missing: str, malformed: str
) -> T:
    """``parse`` of the text of the user's file ``path``; an :class:`InputError` ``missing`` where there is
    no such file, ``"PATH: " + malformed.format(error)`` where ``parse`` raises ``invalid``."""
    try:
        return parse(path.read_text())
    except FileNotFoundError:
        raise InputError(missing) from None
    except invalid as exc:
        raise InputError(f"{path}: {malformed.format(exc)}") from None
