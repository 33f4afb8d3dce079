"""SIGINT and SIGTERM, handled alike at every phase of a command (README, "When things
go wrong").

`handling()` installs the handlers for the duration of a command (the CLI does this
first, before any heavy import).  From then on:

- the *first* signal raises `Interrupted` (a KeyboardInterrupt, so that code written for
  Ctrl-C needs nothing else) where the command is interruptible: during start-up, in a
  simulation (`interruptible()`, around `Simulator.AdvanceTo`), while a preview or a
  report is computed;
- inside `deferred()` (writing a run folder) a signal is only recorded, and raises
  nothing; a signal recorded while deferred is raised on entering `interruptible()`, so
  that a simulation that has not started yet does not start;
- every later signal is only recorded: at most one `Interrupted` is raised per command,
  so a second Ctrl-C 10 ms after the first (or `timeout` signalling the whole process
  group) cannot cut the writing of what the first one saved;
- `received()` tells which signal came first, and `exit_code(code)` turns it into
  128 + its number (130 for SIGINT, 143 for SIGTERM) whatever the command did after it.

SIGXFSZ (a file grew past `ulimit -f`) is ignored while the handlers are installed, so
that such a write fails with an OSError (EFBIG) that the caller reports, instead of
killing the process and leaving a temporary file behind.

Without `handling()` (docksim used as a library) nothing is installed: Python's own
SIGINT handler raises KeyboardInterrupt anywhere, and `deferred()`/`interruptible()`
change nothing.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator, Optional

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """The first SIGINT or SIGTERM of a command; `signum` says which."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _State:
    def __init__(self):
        self.installed = 0  # Depth of handling() blocks.
        self.first: Optional[int] = None  # The first signal's number.
        self.count = 0  # Signals received.
        self.raised = False  # Whether Interrupted has been raised.
        self.defer = 0  # Depth of deferred() blocks (minus interruptible() inside them).


_state = _State()


def _handler(signum, frame) -> None:
    _state.count += 1
    if _state.first is None:
        _state.first = signum
    if _state.defer == 0 and not _state.raised:
        _state.raised = True
        raise Interrupted(signum)


@contextlib.contextmanager
def handling() -> Iterator[None]:
    """Installs the SIGINT/SIGTERM handlers (and ignores SIGXFSZ) in the main thread for
    the block; restores the previous handlers and forgets the signals on leaving."""
    if threading.current_thread() is not threading.main_thread():
        yield  # Python delivers signals to the main thread only.
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    previous_xfsz = signal.getsignal(signal.SIGXFSZ) if hasattr(signal, "SIGXFSZ") else None
    if _state.installed == 0:
        _state.__init__()
    _state.installed += 1
    try:
        for s in SIGNALS:
            signal.signal(s, _handler)
        if previous_xfsz is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        yield
    finally:
        _state.installed -= 1
        for s, h in previous.items():
            signal.signal(s, h)
        if previous_xfsz is not None:
            signal.signal(signal.SIGXFSZ, previous_xfsz)
        if _state.installed == 0:
            _state.__init__()


def installed() -> bool:
    return _state.installed > 0


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A block that no signal interrupts (writing outputs); signals are recorded."""
    _state.defer += 1
    try:
        yield
    finally:
        _state.defer -= 1


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """A block that the first signal interrupts (a simulation), also inside
    `deferred()`; raises at once if a signal arrived before it and was not raised."""
    saved = _state.defer
    _state.defer = 0
    try:
        if installed() and _state.first is not None and not _state.raised:
            _state.raised = True
            raise Interrupted(_state.first)
        yield
    finally:
        _state.defer = saved


def received() -> Optional[int]:
    """The number of the first signal received since `handling()` began, or None."""
    return _state.first


def received_name() -> Optional[str]:
    return None if _state.first is None else signal.Signals(_state.first).name


def exit_code(code: int) -> int:
    """`code`, or 128 + the first signal's number if a signal arrived."""
    return code if _state.first is None else 128 + _state.first
