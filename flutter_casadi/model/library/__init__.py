"""Built-in models by name, and user models given as ``path/to/file.py:function``.

A built-in model's module (and CasADi with it) is imported only when the model is built, so that a
name is checked, and the names listed, without the numerics. The ``*-deadband`` models are
piecewise-smooth (:class:`~flutter_casadi.model.piecewise.PiecewiseModel`, a true freeplay): their
analysis is the problem file's ``segmented`` kind; what takes a smooth model only gets it through
:func:`smooth_model`, which names what to use instead.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from importlib import import_module
from pathlib import Path
from typing import TYPE_CHECKING

from ...errors import ModelError

if TYPE_CHECKING:
    from ..ode import Model
    from ..piecewise import PiecewiseModel


def _builtin(module: str, function: str) -> Callable[[], Model | PiecewiseModel]:
    """The builder ``function`` of the built-in module ``module``, imported on the first call."""

    def build() -> Model | PiecewiseModel:
        return getattr(import_module(f".{module}", __name__), function)()

    build.__name__ = build.__qualname__ = function
    return build


BUILTIN: dict[str, Callable[[], Model | PiecewiseModel]] = {
    "basic": _builtin("basic", "basic"),
    "basic-freeplay": _builtin("basic", "basic_freeplay"),
    "basic-deadband": _builtin("basic", "basic_deadband"),
    "gimballed": _builtin("gimballed", "gimballed"),
    "gimballed-freeplay": _builtin("gimballed", "gimballed_freeplay"),
    "gimballed-deadband": _builtin("gimballed", "gimballed_deadband"),
}
# the arctangent-smoothed twin of each true-deadband model
SMOOTHED = {"basic-deadband": "basic-freeplay", "gimballed-deadband": "gimballed-freeplay"}


def load_model(name: str) -> Model | PiecewiseModel:
    """A built-in model by name, or ``file.py:function`` calling ``function()`` from that file (a
    :class:`~flutter_casadi.model.ode.Model` or a piecewise-smooth model)."""
    if name in BUILTIN:
        return BUILTIN[name]()
    if ":" in name and name.rsplit(":", 1)[0].endswith(".py"):
        path, func = name.rsplit(":", 1)
        return _load_user_model(Path(path), func)
    known = ", ".join(BUILTIN)
    raise ModelError(f"unknown model {name!r} (built-in: {known}; or give path/to/file.py:function)")


def _load_user_model(path: Path, func: str) -> Model:
    if not path.is_file():
        raise ModelError(f"model file not found: {path}")
    spec = importlib.util.spec_from_file_location(f"user_model_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # a user's file may fail in any way: report it in one line
        raise ModelError(f"could not import {path}: {type(exc).__name__}: {exc}") from None
    builder = getattr(module, func, None)
    if not callable(builder):
        raise ModelError(f"{path} has no function {func!r}")
    try:
        model = builder()
    except ModelError:
        raise
    except Exception as exc:
        raise ModelError(f"{path}:{func}() failed: {type(exc).__name__}: {exc}") from None
    from ..ode import Model  # loaded by the user's file already
    from ..piecewise import PiecewiseModel

    if not isinstance(model, (Model, PiecewiseModel)):
        raise ModelError(f"{path}:{func}() returned {type(model).__name__}, not flutter_casadi.Model")
    return model


def smooth_model(name: str, what: str) -> Model:
    """:func:`load_model`'s model ``name`` where ``what`` (a command, say) takes a smooth model only:
    a piecewise-smooth one is a :class:`ModelError` of one line naming what to use instead."""
    model = load_model(name)
    from ..piecewise import PiecewiseModel

    if isinstance(model, PiecewiseModel):
        twin = f", or the smoothed model {SMOOTHED[name]!r}" if name in SMOOTHED else ""
        raise ModelError(
            f"model {name!r} is piecewise-smooth (a true deadband) and {what} takes a smooth model: "
            'run a problem file with kind = "segmented" (flutter-track run problems/deadband_fig09.toml)'
            f"{twin}"
        )
    return model
