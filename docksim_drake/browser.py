"""A headless Chromium driven over the DevTools protocol, for preview.png and the
browser test.  Standard library only: the protocol runs over a pipe
(`--remote-debugging-pipe`: the browser reads commands on its fd 3 and writes replies
on its fd 4, each message JSON ending in a NUL byte), so no port is opened and no
Python package is needed.  The browser is Debian's `chromium` (or the executable
named by the DOCKSIM_CHROMIUM environment variable).
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",  # Software WebGL (Meshcat needs WebGL).
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--hide-scrollbars",
    "--mute-audio",
    "--allow-file-access-from-files",
)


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


_TRAMPOLINE = """
import os, sys
a, b = int(sys.argv[1]), int(sys.argv[2])
os.dup2(a, 3)
os.dup2(b, 4)
os.close(a)
os.close(b)
os.execv(sys.argv[3], sys.argv[3:])
"""


def _move_high(fd: int) -> int:
    high = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return high


class HeadlessChromium:
    """One headless Chromium with one page, as a context manager:

        with HeadlessChromium(width=1600, height=800) as browser:
            browser.open(Path("recording.html"))
            browser.wait_for("window.docksim && window.docksim.ready")
            png = browser.screenshot()
    """

    def __init__(self, executable: Optional[str] = None, *, width: int = 1280, height: int = 720, timeout: float = 60.0):
        self._executable = executable or find_chromium()
        if self._executable is None:
            raise BrowserError("chromium not found (install Debian's chromium, or set DOCKSIM_CHROMIUM)")
        self._size = (int(width), int(height))
        self._timeout = float(timeout)
        self._process = None
        self._next_id = 0
        self._buffer = b""
        self._session = None
        self.console: list[str] = []  # Console messages and exceptions of the page.

    # -- Process. -------------------------------------------------------------

    def __enter__(self) -> "HeadlessChromium":
        self._profile = tempfile.mkdtemp(prefix="docksim-chromium-")
        self._log = tempfile.TemporaryFile()
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # The child's ends move to fds >= 10, so that they never collide with 3 and 4.
        to_browser_r, from_browser_w = (_move_high(fd) for fd in (to_browser_r, from_browser_w))
        args = [
            self._executable,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={self._profile}",
            f"--window-size={self._size[0]},{self._size[1]}",
            "--remote-debugging-pipe",
            "about:blank",
        ]
        # A Python trampoline moves the pipe ends onto fds 3 and 4, where Chromium
        # expects them, and execs it.
        try:
            self._process = subprocess.Popen(
                [sys.executable, "-c", _TRAMPOLINE, str(to_browser_r), str(from_browser_w), *args],
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=self._log,
                pass_fds=(to_browser_r, from_browser_w),
                start_new_session=True,
            )
        except OSError as e:
            self._cleanup()
            raise BrowserError(f"cannot start {self._executable}: {e}") from None
        finally:
            os.close(to_browser_r)
            os.close(from_browser_w)
        try:
            target = self._call("Target.createTarget", {"url": "about:blank"}, session=False)["targetId"]
            self._session = self._call("Target.attachToTarget", {"targetId": target, "flatten": True}, session=False)[
                "sessionId"
            ]
            self._call("Page.enable")
            self._call("Runtime.enable")
            self.set_viewport(*self._size)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc) -> None:
        if self._process is not None:
            try:
                self._send("Browser.close", {}, session=False)
            except OSError:
                pass
            try:
                self._process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
            self._process = None
        self._cleanup()

    def _cleanup(self) -> None:
        for fd in ("_to_browser", "_from_browser"):
            if getattr(self, fd, None) is not None:
                try:
                    os.close(getattr(self, fd))
                except OSError:
                    pass
                setattr(self, fd, None)
        if getattr(self, "_profile", None):
            shutil.rmtree(self._profile, ignore_errors=True)
            self._profile = None

    def _browser_log(self) -> str:
        try:
            self._log.seek(0)
            lines = self._log.read().decode(errors="replace").strip().splitlines()
            return lines[-1] if lines else ""
        except (OSError, ValueError):
            return ""

    # -- Protocol. ------------------------------------------------------------

    def _send(self, method: str, params: dict, session: bool = True) -> int:
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params}
        if session and self._session:
            message["sessionId"] = self._session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        return self._next_id

    def _receive(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise BrowserError("chromium did not answer in time")
            ready, _, _ = select.select([self._from_browser], [], [], remaining)
            if not ready:
                continue
            chunk = os.read(self._from_browser, 1 << 20)
            if not chunk:
                raise BrowserError(f"chromium exited: {self._browser_log() or 'no message'}")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def _call(self, method: str, params: Optional[dict] = None, session: bool = True, timeout: Optional[float] = None):
        deadline = time.monotonic() + (self._timeout if timeout is None else timeout)
        call_id = self._send(method, params or {}, session)
        while True:
            message = self._receive(deadline)
            if message.get("id") == call_id:
                if "error" in message:
                    raise BrowserError(f"{method}: {message['error'].get('message', message['error'])}")
                return message.get("result", {})
            self._on_event(message)

    def _on_event(self, message: dict) -> None:
        method = message.get("method")
        params = message.get("params", {})
        if method == "Runtime.consoleAPICalled":
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in params.get("args", []))
            self.console.append(f"console.{params.get('type')}: {text}")
        elif method == "Runtime.exceptionThrown":
            details = params.get("exceptionDetails", {})
            self.console.append(f"exception: {details.get('exception', {}).get('description', details.get('text'))}")

    # -- Page. ----------------------------------------------------------------

    def open(self, target) -> None:
        """Navigate to a URL, or to a local file given as a Path."""
        url = Path(target).resolve().as_uri() if isinstance(target, Path) else str(target)
        result = self._call("Page.navigate", {"url": url})
        if result.get("errorText"):
            raise BrowserError(f"cannot open {url}: {result['errorText']}")

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (promises are awaited)."""
        result = self._call(
            "Runtime.evaluate", {"expression": expression, "returnByValue": True, "awaitPromise": True}
        )
        if "exceptionDetails" in result:
            details = result["exceptionDetails"]
            raise BrowserError(f"JavaScript error: {details.get('exception', {}).get('description', details.get('text'))}")
        return result.get("result", {}).get("value")

    def wait_for(self, expression: str, timeout: Optional[float] = None, poll: float = 0.05):
        """Evaluates `expression` until it is truthy; returns its value."""
        deadline = time.monotonic() + (self._timeout if timeout is None else timeout)
        while True:
            value = self.evaluate(expression)
            if value:
                return value
            if time.monotonic() > deadline:
                raise BrowserError(f"timed out waiting for {expression!r}")
            time.sleep(poll)

    def set_viewport(self, width: int, height: int) -> None:
        """Sets the page's viewport size [px] (device scale factor 1)."""
        self._call(
            "Emulation.setDeviceMetricsOverride",
            {"width": int(width), "height": int(height), "deviceScaleFactor": 1, "mobile": False},
        )

    def screenshot(self) -> bytes:
        """PNG of the page's viewport."""
        result = self._call("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": False})
        return base64.b64decode(result["data"])
