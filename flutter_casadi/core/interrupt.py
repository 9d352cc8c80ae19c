"""Stopping a run on SIGINT or SIGTERM: the first signal stops it cleanly, a second one at once.

Inside :func:`handling` (the command line runs every command in it) both signals go to one
handler: the first records the signal and raises :class:`KeyboardInterrupt` in the running Python
code. The engine ends its branch there as ``interrupted``; every loop above it (families, switching,
curves, studies) stops on :func:`stopping` and returns what it has, and a block that is not the
engine's keeps its results through :func:`partial`. Since a library may swallow the exception
(CasADi does while IPOPT runs), the engine also checks :func:`requested` at every step. A long call
into a library that checks no signal at all (CasADi building an IPOPT solver: seconds of C++) goes
through :func:`interruptible`. What exists is then written through :func:`keep` (under
:func:`writing`). A second signal exits the process at once with ``128 + signal``.

Outside :func:`handling` (a script, a test) Ctrl-C is Python's own: the engine still ends its branch
as interrupted and the loops above it stop on the branch, but anywhere else the exception propagates.
"""

from __future__ import annotations

import atexit
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager, suppress
from typing import TypeVar

T = TypeVar("T")
SIGNALS = (signal.SIGINT, signal.SIGTERM)
_requested: int | None = None  # the first signal received inside handling(), or None


def requested() -> int | None:
    """The number of the signal that asked the run to stop, or None."""
    return _requested


def stopping(branches: Iterable = ()) -> bool:
    """Whether the run is to stop: a signal arrived, or one of ``branches`` was interrupted."""
    return _requested is not None or any(b.interrupted for b in branches)


def is_stop(exc: BaseException) -> bool:
    """Whether ``exc`` stops the run: a :class:`KeyboardInterrupt`, or any error after a handled signal
    (a library may turn the interrupt into an error of its own: CasADi raises ``RuntimeError`` or
    ``SystemError`` when it meets the exception inside its C++)."""
    return isinstance(exc, KeyboardInterrupt) or (_requested is not None and isinstance(exc, Exception))


def check() -> None:
    """Raise :class:`KeyboardInterrupt` if a signal asked the run to stop (for the loops that a library
    may have hidden the first one from)."""
    if _requested is not None:
        raise KeyboardInterrupt


def exit_code() -> int:
    """``128 + signal``: 130 after SIGINT, 143 after SIGTERM (0 when none arrived)."""
    return 0 if _requested is None else 128 + _requested


@contextmanager
def partial() -> Iterator[None]:
    """A block whose results so far are kept when a handled signal interrupts it (the block ends and
    the code after it runs; :func:`is_stop`); outside :func:`handling` the interrupt propagates as
    usual."""
    try:
        yield
    except (KeyboardInterrupt, Exception) as exc:
        if _requested is None or not is_stop(exc):
            raise


@contextmanager
def handling() -> Iterator[None]:
    """Run the block with SIGINT and SIGTERM routed to the run's handler (restored after it)."""
    global _requested
    _requested = None
    with _routed_to(_first):
        yield


@contextmanager
def writing() -> Iterator[None]:
    """While what exists is written after a stop: any further signal exits at once."""
    with _routed_to(_again):
        yield


@contextmanager
def deferred() -> Iterator[None]:
    """A block in which a first SIGINT or SIGTERM (one the run's handler or Python's Ctrl-C would raise
    as :class:`KeyboardInterrupt`) is only recorded (:func:`requested`), for the code after it to
    :func:`check`: a wait inside a library whose locks an exception raised at an arbitrary point
    would leave held (a process pool's futures). A second signal still exits at once. Outside the
    main thread the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {signum: signal.getsignal(signum) for signum in SIGNALS}
    raising = (_first, signal.default_int_handler)
    try:
        for signum, handler in previous.items():
            if handler in raising:
                signal.signal(signum, _record)
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


@contextmanager
def _routed_to(handler: Callable[[int, object], None]) -> Iterator[None]:
    """Run the block with SIGINT and SIGTERM going to ``handler``, the previous handlers restored after it."""
    previous = {signum: signal.getsignal(signum) for signum in SIGNALS}
    for signum in SIGNALS:
        signal.signal(signum, handler)
    try:
        yield
    finally:
        for signum, handler_before in previous.items():
            signal.signal(signum, handler_before)


def keep(write: Callable[[bool], T], stopped: bool) -> T:
    """``write(stopped)``: a run's results written at its end, under :func:`writing` after a stop. A
    first handled signal during the write stops the run there: the results are written again, as
    stopped, under :func:`writing` (so a signal never leaves them half written unless it is a second)."""
    if not stopped:
        try:
            return write(False)
        except (KeyboardInterrupt, Exception) as exc:
            if _requested is None or not is_stop(exc):
                raise
    with writing():
        return write(True)


def interruptible(function: Callable[..., T], *args) -> T:
    """``function(*args)`` run in a thread while this one waits, so that a signal is handled at once:
    for a long call that holds no signal check of its own (and releases the GIL, as CasADi does).

    On :class:`KeyboardInterrupt` the call is abandoned in its daemon thread and raises on here; the
    process then ends with ``os._exit`` once the interpreter begins to exit (a library still running
    in a thread would crash its teardown), with the code of :func:`exit_code` (130 if none).
    """
    outcome: dict[str, object] = {}

    def run() -> None:
        try:
            outcome["value"] = function(*args)
        except BaseException as exc:  # handed to the caller's thread
            outcome["error"] = exc

    thread = threading.Thread(
        target=run, name=f"interruptible {getattr(function, '__name__', '')}", daemon=True
    )
    thread.start()
    try:
        while thread.is_alive():
            thread.join(0.05)
    except KeyboardInterrupt:
        atexit.register(_exit_at_once)
        raise
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def _exit_at_once() -> None:
    for stream in (sys.stdout, sys.stderr):
        with suppress(OSError, ValueError):
            stream.flush()
    os._exit(exit_code() or 130)


def _first(signum: int, frame) -> None:
    _record(signum, frame)
    raise KeyboardInterrupt


def _record(signum: int, frame) -> None:
    global _requested
    if _requested is not None:
        _again(signum, frame)
    _requested = signum


def _again(signum: int, frame) -> None:
    os.write(2, b"\nstopped at once\n")
    os._exit(128 + signum)
