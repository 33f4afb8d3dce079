"""SIGINT and SIGTERM, handled alike at every phase of a command (README, "When things
go wrong").

`handling()` installs the handlers for the duration of a command (the CLI does this
first, before any heavy import).  From then on:

- the *first* signal raises `Interrupted` (a KeyboardInterrupt, so that code written for
  Ctrl-C needs nothing else) where the command is interruptible: during start-up, in a
  simulation (`interruptible()`, around `Simulator.AdvanceTo`), while a preview or a
  report is computed;
- inside `deferred()` (writing a run folder) a signal is only recorded, and raises
  nothing; once a signal has arrived, entering `interruptible()` raises at once, so
  that a simulation that has not started yet does not start;
- every later signal is only recorded (the handler raises for the first one only),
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
import sys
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
def handling(exiting: bool = False) -> Iterator[None]:
    """Installs the SIGINT/SIGTERM handlers (and ignores SIGXFSZ) in the main thread for
    the block; restores the previous handlers and forgets the signals on leaving.

    `exiting`: the process ends after the block (a program's main): SIGINT and SIGTERM
    are then ignored instead of restored, so that a late signal (the second of two)
    cannot kill the process between the block and its exit."""
    if threading.current_thread() is not threading.main_thread():
        yield  # Python delivers signals to the main thread only.
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    previous_xfsz = signal.getsignal(signal.SIGXFSZ) if hasattr(signal, "SIGXFSZ") else None
    previous_hook = sys.unraisablehook
    if _state.installed == 0:
        _state.__init__()
    _state.installed += 1

    def unraisable(info):
        # An Interrupted raised inside a finalizer (__del__, a weakref callback) cannot
        # propagate; Python would print it and carry on.  Say nothing: interruptible()
        # and the commands' phase checks see that it was raised.
        if not isinstance(info.exc_value, Interrupted):
            previous_hook(info)

    try:
        for s in SIGNALS:
            signal.signal(s, _handler)
        if previous_xfsz is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        sys.unraisablehook = unraisable
        yield
    finally:
        _state.installed -= 1
        for s, h in previous.items():
            signal.signal(s, signal.SIG_IGN if exiting else h)
        if previous_xfsz is not None:
            signal.signal(signal.SIGXFSZ, previous_xfsz)
        sys.unraisablehook = previous_hook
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
    `deferred()`; raises at once if a signal has arrived already."""
    saved = _state.defer
    _state.defer = 0
    try:
        if installed() and _state.first is not None:
            # A signal came before the block (or was swallowed where it was raised): the
            # simulation does not start.  Safe to raise again: nothing is written here.
            _state.raised = True
            raise Interrupted(_state.first)
        raised_before = _state.raised
        yield
        if _state.raised and not raised_before:
            # Raised inside the block but swallowed on the way (by a finalizer, or by
            # code that caught it): the block must still end as interrupted.
            raise Interrupted(_state.first)
    finally:
        _state.defer = saved


def received() -> Optional[int]:
    """The number of the first signal received since `handling()` began, or None."""
    return _state.first


def interrupted() -> bool:
    """Whether the first signal has been raised as `Interrupted`: an exception that
    follows it (a library cut short may re-raise it as its own error) is its doing."""
    return _state.raised


def received_name() -> Optional[str]:
    return None if _state.first is None else signal.Signals(_state.first).name


def exit_code(code: int) -> int:
    """`code`, or 128 + the first signal's number if a signal arrived."""
    return code if _state.first is None else 128 + _state.first
