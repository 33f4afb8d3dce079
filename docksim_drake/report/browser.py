"""A headless Chromium driven by Playwright (sync API), for preview.png and the
browser test.

The browser is the installed one, Debian's `chromium` (or the executable named by the
DOCKSIM_CHROMIUM environment variable), launched through Playwright's
`executable_path`: no browser build of Playwright's own is downloaded or needed
(`playwright install` is never run; the `playwright` wheel carries only its driver).
Playwright talks to Chromium over a pipe, so no port is opened.

Each HeadlessChromium runs Playwright on a thread of its own: Playwright's sync API
refuses a thread whose asyncio loop is running (a Jupyter kernel's), and two of them
cannot share one thread.  Every call is bounded in time and fails with a one-line
BrowserError: Playwright's own timeouts bound navigation, evaluation, waiting and
screenshots; should the browser stop answering altogether (a wedged process answers
nothing, not even a timeout), it is killed, which ends the call.  The browser is
closed on leaving the `with` block whatever ended it, a KeyboardInterrupt included,
and whatever still runs with the block's private profile folder is killed.
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import signal
import tempfile
import threading
from concurrent.futures import Future
from concurrent.futures import wait as wait_for_futures
from pathlib import Path
from typing import Callable, Optional

from playwright.sync_api import Error as PlaywrightError
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError
from playwright.sync_api import sync_playwright

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
# Passed to Chromium on top of Playwright's own switches.  Playwright already adds most
# of these (and --headless, from headless=True); they are repeated so that what this
# browser must never do does not rest on Playwright's defaults.
CHROMIUM_FLAGS = (
    "--no-sandbox",  # Runs as root (CI, containers); the pages are our own files.
    "--disable-gpu",  # No GPU here: render on the CPU ...
    "--enable-unsafe-swiftshader",  # ... with SwiftShader, for WebGL (Meshcat needs WebGL).
    "--allow-file-access-from-files",  # recording.html is opened from disk.
    # Offline and quiet: nothing fetched, updated or synchronised behind the page's back.
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-quic",
    "--disable-sync",
    "--disable-extensions",
    "--no-first-run",
    "--no-default-browser-check",
    "--hide-scrollbars",
    "--mute-audio",
)
# Closing the browser takes ~0.1 s; it is killed if it has not closed
# CLOSE_TIMEOUT + KILL_GRACE seconds on [s].
CLOSE_TIMEOUT = 5.0
# How long past a call's own timeout the browser is given before it is killed [s]:
# Playwright's timeout, with its clearer message, comes first.
KILL_GRACE = 5.0

# Run the caller's JavaScript as Chrome's console does: a script (statements allowed)
# in the page's global scope, its completion value returned (`evaluate` awaits it).
# What it throws comes back as a value: thrown inside Playwright's wait, it would also
# reach the page's uncaught-error handler (and `console`).
_EVALUATE = """async (expression) => {
  try {
    return { value: await globalThis.eval(expression) };
  } catch (e) {
    return { error: e instanceof Error ? `${e.name}: ${e.message}` : String(e) };
  }
}"""
_CONDITION = """(expression) => {
  try {
    const value = globalThis.eval(expression);
    return value ? { value } : null;
  } catch (e) {
    return { error: e instanceof Error ? `${e.name}: ${e.message}` : String(e) };
  }
}"""


class BrowserError(RuntimeError):
    """The browser could not be started, or a page did not do what was asked."""


def find_chromium() -> Optional[str]:
    """Path of a Chromium executable, or None.  DOCKSIM_CHROMIUM overrides the search."""
    override = os.environ.get("DOCKSIM_CHROMIUM")
    if override:
        return override if shutil.which(override) else None
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def processes_using_profile(profile: str) -> list[int]:
    """Ids of the running processes whose command line names the user-data folder
    `profile` (a Chromium and all its children carry `--user-data-dir=...`).  Reads
    Linux's /proc; an empty list where there is none."""
    needle = f"--user-data-dir={profile}".encode()
    pids = []
    try:
        entries = os.listdir("/proc")
    except OSError:
        return pids
    for entry in entries:
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                args = f.read().split(b"\0")
        except OSError:  # Gone meanwhile.
            continue
        if needle in args:
            pids.append(int(entry))
    return pids


def _one_line(error: BaseException) -> str:
    """A Playwright error's message without the API name before it ("Page.goto: ")
    and without the stack and call log after it."""
    lines = (getattr(error, "message", None) or str(error)).strip().splitlines()
    return re.sub(r"^[A-Za-z]+\.[A-Za-z_]+: ", "", lines[0] if lines else "").strip() or type(error).__name__


def _short(expression: str, limit: int = 60) -> str:
    text = " ".join(expression.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


class _CallThread:
    """A daemon thread that runs the functions given to it one at a time, in order
    (Playwright's sync objects belong to the thread that made them).  A daemon: a
    call that never returns does not keep the interpreter from exiting."""

    def __init__(self):
        self._calls: queue.SimpleQueue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name="docksim-chromium", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._calls.get()
            if item is None:
                return
            future, function = item
            if future.set_running_or_notify_cancel():
                try:
                    future.set_result(function())
                except BaseException as e:
                    future.set_exception(e)

    def submit(self, function: Callable) -> Future:
        future: Future = Future()
        self._calls.put((future, function))
        return future

    def stop(self) -> None:
        self._calls.put(None)


class HeadlessChromium:
    """One headless Chromium with one page, as a context manager:

        with HeadlessChromium(width=1600, height=800) as browser:
            browser.open(Path("recording.html"))
            browser.wait_for("window.docksim && window.docksim.ready")
            png = browser.screenshot()

    `timeout` [s] bounds each call; the viewport is `width` x `height` CSS pixels at a
    device scale factor of 1.  `console` lists the page's console messages
    ("console.log: ...") and uncaught exceptions ("exception: TypeError: ...").
    """

    def __init__(self, executable: Optional[str] = None, *, width: int = 1280, height: int = 720, timeout: float = 60.0):
        self._executable = executable or find_chromium()
        if self._executable is None:
            raise BrowserError("chromium not found (install Debian's chromium, or set DOCKSIM_CHROMIUM)")
        self._size = (int(width), int(height))
        self._timeout = float(timeout)
        self._thread: Optional[_CallThread] = None
        self._pending: Optional[Future] = None
        self._profile: Optional[str] = None
        # Playwright's objects; used on self._thread only.
        self._playwright = None
        self._context = None
        self._page = None
        self.console: list[str] = []  # Console messages and exceptions of the page.

    # -- Process. -------------------------------------------------------------

    def __enter__(self) -> "HeadlessChromium":
        self._profile = tempfile.mkdtemp(prefix="docksim-chromium-")
        self._thread = _CallThread()
        try:
            self._call(f"cannot start {self._executable}", self._timeout, self._start)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _start(self) -> None:
        self._playwright = sync_playwright().start()
        # A persistent context, so that the profile folder (and with it every process
        # of this browser) is ours to name, and to remove.
        self._context = self._playwright.chromium.launch_persistent_context(
            self._profile,
            executable_path=self._executable,
            headless=True,
            chromium_sandbox=False,
            args=list(CHROMIUM_FLAGS),
            viewport={"width": self._size[0], "height": self._size[1]},
            device_scale_factor=1,
            timeout=self._timeout * 1000.0,
            # Ctrl-C is the caller's: its KeyboardInterrupt leads to __exit__.
            handle_sigint=False,
        )
        self._page = self._context.pages[0] if self._context.pages else self._context.new_page()
        self._page.set_default_timeout(self._timeout * 1000.0)
        self._page.on("console", lambda m: self.console.append(f"console.{m.type}: {m.text}"))
        self._page.on("pageerror", self._on_page_error)

    def _on_page_error(self, error: PlaywrightError) -> None:
        self.console.append(f"exception: {error.name}: {error.message}" if error.name else f"exception: {error.message}")

    def _stop(self) -> None:
        try:
            if self._context is not None:
                self._context.close()
        except PlaywrightError:
            pass  # Already gone (killed, or exited).
        finally:
            self._context = self._page = None
            if self._playwright is not None:
                self._playwright.stop()  # Ends Playwright's driver process.
                self._playwright = None

    def __exit__(self, *exc) -> None:
        try:
            if self._pending is not None and not self._pending.done():
                self._kill()  # Interrupted in a call: end it now.
            if self._thread is not None:
                self._call("close", CLOSE_TIMEOUT, self._stop)
        except (BrowserError, PlaywrightError):
            pass  # Killed, or gone already.
        finally:
            if self._thread is not None:
                self._thread.stop()
                self._thread = None
            self._kill()  # Whatever is left of the browser (normally nothing).
            if self._profile:
                shutil.rmtree(self._profile, ignore_errors=True)
                self._profile = None

    def _kill(self) -> None:
        """Kills every process of this browser (SIGKILL): its process group (Playwright
        starts Chromium as a group leader) and anything else using its profile."""
        if not self._profile:
            return
        own_group = os.getpgrp()
        for pid in processes_using_profile(self._profile):
            try:
                if os.getpgid(pid) == pid and pid != own_group:
                    os.killpg(pid, signal.SIGKILL)
                else:
                    os.kill(pid, signal.SIGKILL)
            except OSError:  # Already gone.
                pass

    def _call(self, what: str, timeout: float, function: Callable):
        """Runs `function` on the Playwright thread and returns its value; its errors
        become a one-line BrowserError starting with `what`.  Should it not return
        `timeout` + KILL_GRACE seconds on, the browser is killed, which ends it."""
        if self._thread is None:
            raise BrowserError(f"{what}: the browser is not running (use HeadlessChromium in a `with` block)")
        future = self._pending = self._thread.submit(function)
        if not wait_for_futures([future], timeout=timeout + KILL_GRACE).done:
            self._kill()
            wait_for_futures([future], timeout=KILL_GRACE)
            raise BrowserError(f"{what}: chromium did not answer in {timeout + KILL_GRACE:g} s (killed)")
        try:
            return future.result()
        except PlaywrightTimeoutError:
            raise BrowserError(f"{what}: timed out after {timeout:g} s") from None
        except PlaywrightError as e:
            if e.name == "TargetClosedError":
                raise BrowserError(f"{what}: chromium exited ({_one_line(e)})") from None
            raise BrowserError(f"{what}: {_one_line(e)}") from None

    # -- Page. ----------------------------------------------------------------

    def open(self, target) -> None:
        """Navigates to a URL, or to a local file given as a Path, and waits for the
        page's load event."""
        url = Path(target).resolve().as_uri() if isinstance(target, Path) else str(target)
        self._call(
            f"cannot open {url}",
            self._timeout,
            lambda: self._page.goto(url, wait_until="load", timeout=self._timeout * 1000.0),
        )

    def evaluate(self, expression: str):
        """The value of a JavaScript expression (or script: its completion value) in
        the page, as JSON (a returned Promise is awaited).  A thrown exception, or a
        rejected Promise, raises BrowserError."""
        # wait_for_function rather than Page.evaluate, for its timeout: _EVALUATE
        # returns a Promise, which counts as truthy, so it runs once and the call
        # returns what the Promise resolves to.
        result = self._call(
            f"evaluating {_short(expression)!r}",
            self._timeout,
            lambda: self._json(self._page.wait_for_function(_EVALUATE, arg=expression, timeout=self._timeout * 1000.0)),
        )
        if "error" in result:
            raise BrowserError(f"JavaScript error in {_short(expression)!r}: {result['error']}")
        return result.get("value")

    def wait_for(self, expression: str, timeout: Optional[float] = None, poll: float = 0.05):
        """Evaluates `expression` every `poll` seconds until it is truthy, and returns
        its value (as JSON); BrowserError after `timeout` [s] (default: the browser's),
        or as soon as it throws.  A condition: a Promise is not awaited here."""
        timeout = self._timeout if timeout is None else float(timeout)
        result = self._call(
            f"waiting for {_short(expression)!r}",
            timeout,
            lambda: self._json(
                self._page.wait_for_function(
                    _CONDITION, arg=expression, timeout=timeout * 1000.0, polling=max(1.0, poll * 1000.0)
                )
            ),
        )
        if "error" in result:
            raise BrowserError(f"JavaScript error in {_short(expression)!r}: {result['error']}")
        return result.get("value")

    @staticmethod
    def _json(handle):
        try:
            return handle.json_value()
        finally:
            handle.dispose()

    def set_viewport(self, width: int, height: int) -> None:
        """Sets the page's viewport size [px] (device scale factor 1)."""
        size = {"width": int(width), "height": int(height)}
        self._call("cannot set the viewport", self._timeout, lambda: self._page.set_viewport_size(size))

    def screenshot(self) -> bytes:
        """PNG of the page's viewport."""
        return self._call(
            "screenshot",
            self._timeout,
            lambda: self._page.screenshot(type="png", full_page=False, timeout=self._timeout * 1000.0),
        )
