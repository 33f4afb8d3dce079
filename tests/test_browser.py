"""The headless-browser wrapper (docksim_drake/report/browser.py) on a small page written
here: evaluation, Promises, waiting, errors, screenshots, and that the browser is gone
after its `with` block however the block ended (skipped where chromium is missing)."""

import asyncio
import os
import signal
import threading
from pathlib import Path

import numpy as np
import pytest

from docksim_drake.report import browser as browser_module
from docksim_drake.report.browser import CHROMIUM_FLAGS, BrowserError, HeadlessChromium, find_chromium, processes_using_profile
from tests.test_visualization import read_png

pytestmark = pytest.mark.skipif(
    find_chromium() is None, reason="chromium is not installed (CI installs Debian's chromium in .ci/run)"
)

BACKGROUND = (10, 200, 30)  # The page's colour, rgb.
PAGE = f"""<!doctype html>
<html><head><title>browser test</title></head>
<body style="margin: 0; background: rgb{BACKGROUND};">
<script>
  window.answer = 42;
  console.log("loaded", window.answer);
</script>
</body></html>
"""


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("browser") / "page.html"
    path.write_text(PAGE)
    return path


@pytest.fixture(scope="module")
def browser(page):
    with HeadlessChromium(width=333, height=222, timeout=20) as b:
        b.open(page)
        yield b


def one_line_error(excinfo) -> str:
    message = str(excinfo.value)
    assert message and "\n" not in message, message
    return message


def browser_process(profile: str) -> int:
    """The browser's main process: the leader of the process group of them all."""
    leaders = [pid for pid in processes_using_profile(profile) if os.getpgid(pid) == pid]
    assert len(leaders) == 1, leaders
    assert leaders[0] != os.getpgrp()
    return leaders[0]


def assert_gone(profile: str) -> None:
    assert processes_using_profile(profile) == []
    assert not Path(profile).exists()


def test_evaluate_returns_json_and_runs_scripts_in_the_page(browser):
    assert browser.evaluate("answer + 1") == 43
    assert browser.evaluate("document.title") == "browser test"
    assert browser.evaluate("({a: [1, 2.5, 'x', null, true]})") == {"a": [1, 2.5, "x", None, True]}
    assert browser.evaluate("undefined") is None
    # A script: its completion value; its var declarations are the page's globals.
    assert browser.evaluate("var z = 5; z * 2") == 10
    assert browser.evaluate("window.z") == 5
    assert "console.log: loaded 42" in browser.console


def test_evaluate_awaits_a_returned_promise(browser):
    assert browser.evaluate("new Promise(r => setTimeout(() => r({ok: [1, 2]}), 50))") == {"ok": [1, 2]}
    assert browser.evaluate("(async function (x) { await null; return x * 3; })(7)") == 21
    assert browser.evaluate("Promise.resolve(0)") == 0


def test_wait_for_returns_the_value_once_it_is_truthy(browser):
    assert browser.evaluate("window.later = 0; setTimeout(() => { window.later = 'here'; }, 200); window.later") == 0
    assert browser.wait_for("window.later") == "here"
    with pytest.raises(BrowserError) as e:
        browser.wait_for("window.never", timeout=0.3)
    assert "timed out" in one_line_error(e) and "window.never" in str(e.value)


def test_script_errors_raise_one_line_and_are_not_page_exceptions(browser):
    cases = {
        "nosuch.thing": "ReferenceError: nosuch is not defined",
        "Promise.reject(new Error('boom'))": "Error: boom",
        "new Promise(r => setTimeout(r, 10)).then(() => { throw new RangeError('later'); })": "RangeError: later",
        "throw 42": "42",
        "this is not javascript": "SyntaxError",
    }
    for expression, expected in cases.items():
        with pytest.raises(BrowserError) as e:
            browser.evaluate(expression)
        assert expected in one_line_error(e)
    with pytest.raises(BrowserError) as e:
        browser.wait_for("nosuch.condition")
    assert "ReferenceError" in one_line_error(e)
    assert browser.evaluate("1") == 1  # The page is still usable.
    assert not [m for m in browser.console if m.startswith("exception")], browser.console
    # What the page itself leaves uncaught is reported.
    browser.evaluate("setTimeout(() => { throw new TypeError('uncaught'); }, 0); true")
    for _ in range(100):  # Console events arrive with the calls that follow.
        if "exception: TypeError: uncaught" in browser.console:
            break
        browser.evaluate("new Promise(r => setTimeout(r, 20))")
    assert "exception: TypeError: uncaught" in browser.console


def test_screenshot_is_a_png_of_the_viewport(browser):
    image = read_png(browser.screenshot())
    assert image.shape[:2] == (222, 333)
    assert np.abs(image[111, 166, :3].astype(int) - BACKGROUND).max() <= 2
    browser.set_viewport(200, 120)
    try:
        assert browser.evaluate("[innerWidth, innerHeight]") == [200, 120]
        assert read_png(browser.screenshot()).shape[:2] == (120, 200)
    finally:
        browser.set_viewport(333, 222)


def test_opening_a_missing_file_raises(browser, tmp_path):
    with pytest.raises(BrowserError) as e:
        browser.open(tmp_path / "missing.html")
    assert "ERR_FILE_NOT_FOUND" in one_line_error(e)


def test_chromium_gets_the_flags(browser):
    with open(f"/proc/{browser_process(browser._profile)}/cmdline", "rb") as f:
        args = f.read().decode().split("\0")
    assert "--headless" in args
    for flag in CHROMIUM_FLAGS:
        assert flag in args


def test_a_missing_executable_raises(tmp_path):
    with pytest.raises(BrowserError) as e:
        with HeadlessChromium(str(tmp_path / "no-such-chromium"), timeout=20):
            pass
    assert "cannot start" in one_line_error(e)


def test_two_browsers_at_once_inside_a_running_event_loop(page):
    """Each browser runs Playwright on its own thread: nesting works, and so does a
    caller whose asyncio loop is running (a Jupyter kernel)."""
    profiles = []

    async def main():
        with HeadlessChromium(width=200, height=100, timeout=20) as a, \
                HeadlessChromium(width=300, height=100, timeout=20) as b:
            a.open(page)
            b.open(page)
            profiles.extend([a._profile, b._profile])
            assert a.evaluate("answer") == b.evaluate("answer") == 42
            assert a.evaluate("innerWidth") == 200 and b.evaluate("innerWidth") == 300
            assert browser_process(a._profile) != browser_process(b._profile)

    asyncio.run(main())
    for profile in profiles:
        assert_gone(profile)


def test_ctrl_c_in_a_call_closes_the_browser(page):
    """A SIGINT while a call waits (here an evaluation that never ends) raises
    KeyboardInterrupt in the caller, and the browser is gone after the block."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            with HeadlessChromium(timeout=30) as b:
                profile = b._profile
                b.open(page)
                threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
                b.evaluate("new Promise(() => {})")
    finally:
        signal.signal(signal.SIGINT, previous)
    assert_gone(profile)


def test_a_wedged_browser_is_killed_and_its_call_fails(page, monkeypatch):
    """A browser that answers nothing (stopped with SIGSTOP) does not hang the caller:
    it is killed once the call's timeout and the grace period are over."""
    monkeypatch.setattr(browser_module, "KILL_GRACE", 1.0)
    with HeadlessChromium(timeout=20) as b:
        profile = b._profile
        b.open(page)
        b._timeout = 1.0  # Short calls from here on.
        os.killpg(browser_process(profile), signal.SIGSTOP)
        with pytest.raises(BrowserError) as e:
            b.set_viewport(100, 100)  # Playwright has no timeout of its own for this.
        assert "did not answer" in one_line_error(e)
        with pytest.raises(BrowserError):
            b.evaluate("1")
    assert_gone(profile)
