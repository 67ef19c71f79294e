"""Starting the dashboard as a real server for a browser: shared by the browser test and ``benchmarks/bench_app.py``."""

from __future__ import annotations

import contextlib
import re
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import IO, Any, TypeVar

from streamlit.proto.BackMsg_pb2 import BackMsg
from streamlit.proto.ForwardMsg_pb2 import ForwardMsg

T = TypeVar("T")
ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
]
# Streamlit's frontend, opened on a page's URL, first probes that page's path for its server endpoints and then the
# root (streamlit/streamlit#7074, open): two 404s in the console that say nothing about the app.
DEEP_LINK_PROBE = re.compile(r"status of 404 \(Not Found\) \(http://[^/]+/[\w-]+/_stcore/(health|host-config)\)$")
TRAIN_ROWS = "4000"
SHOTS_ENV = "NNFB_SCREENSHOTS_DIR"  # where the README's screenshots go (./dev.sh screenshots)  # NNFB_APP_TRAIN_ROWS of the browser tests' servers


def browser_api():
    """``playwright.sync_api``; skips the calling test module, with the reason, when Chromium or Playwright is
    missing (call it at module level)."""
    import pytest

    if not CHROMIUM.exists():
        pytest.skip(
            "Chromium is not installed at /usr/bin/chromium (sudo apt-get install -y chromium)",
            allow_module_level=True,
        )
    return pytest.importorskip("playwright.sync_api", reason="the playwright Python package is not installed")


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def start_dashboard(
    env: Mapping[str, str], output: IO[Any] | int | None = subprocess.DEVNULL
) -> tuple[subprocess.Popen, str]:
    """``streamlit run app.py`` on a free local port with ``env``; returns the process and the app's URL."""
    port = free_port()
    command = [
        sys.executable,
        "-m",
        "streamlit",
        "run",
        "app.py",
        "--server.headless",
        "true",
        "--server.port",
        str(port),
        "--server.address",
        "127.0.0.1",
        "--browser.gatherUsageStats",
        "false",
    ]
    process = subprocess.Popen(command, cwd=ROOT, env=dict(env), stdout=output, stderr=subprocess.STDOUT)
    return process, f"http://127.0.0.1:{port}"


@contextlib.contextmanager
def running(env: Mapping[str, str], log_path: Path, startup_timeout: float = 60) -> Iterator[str]:
    """A running ``streamlit run app.py`` with ``env`` (the whole environment), its output appended to ``log_path``;
    yields its URL, stops it on the way out."""
    with log_path.open("a") as log:
        process, url = start_dashboard(env, log)
        try:
            if not wait_healthy(process, url, startup_timeout):
                raise AssertionError(f"streamlit did not start within {startup_timeout} s; see {log_path}")
            yield url
        finally:
            stop(process)


def wait_healthy(process: subprocess.Popen, url: str, timeout: float) -> bool:
    """Wait until the server answers its health check; False if it exited or ``timeout`` seconds passed."""
    deadline = time.monotonic() + timeout
    while process.poll() is None and time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(f"{url}/_stcore/health", timeout=2) as response:
                if response.read().strip() == b"ok":
                    return True
        except OSError:
            pass
        time.sleep(0.1)
    return False


def stop(process: subprocess.Popen) -> None:
    process.terminate()
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


RUN_DONE = (
    "() => !document.querySelector('[data-testid=\"stStatusWidget\"]') "
    "&& !document.querySelector('[data-testid=\"stSpinner\"]')"
)
QUIET = 0.3  # s without a rerun asked for or reported before a page counts as settled (see ``settle``)


class Runs:
    """The app's script runs, as the page's websocket to the server reports them.

    The browser asks for a run with a ``rerun_script`` message (a click, a widget change, a file uploaded); the
    server says when its script starts and stops running (``session_status_changed``; a ``new_session`` opens
    every run, reruns the script asked for included). ``busy`` while a run is asked for and has not started, or is
    running.
    """

    def __init__(self, page) -> None:
        self.running = False
        self.requested = False
        self.changed = time.monotonic()  # when either last changed
        page.on("websocket", self._watch)
        page.on("request", self._request)

    def _watch(self, socket) -> None:
        if socket.url.endswith("/_stcore/stream"):
            socket.on("framesent", self._sent)
            socket.on("framereceived", self._received)

    def _request(self, request) -> None:
        if "/_stcore/upload_file" in request.url:  # an upload is followed by the run that reads it
            self._set(requested=True)

    def _sent(self, payload) -> None:
        if isinstance(payload, bytes) and BackMsg.FromString(payload).WhichOneof("type") == "rerun_script":
            self._set(requested=True)

    def _received(self, payload) -> None:
        if not isinstance(payload, bytes):
            return
        message = ForwardMsg.FromString(payload)
        kind = message.WhichOneof("type")
        if kind == "new_session":
            self._set(requested=False, running=True)
        elif kind == "session_status_changed":
            running = message.session_status_changed.script_is_running
            self._set(requested=self.requested and not running, running=running)

    def _set(self, **state: bool) -> None:
        for name, value in state.items():
            setattr(self, name, value)
        self.changed = time.monotonic()

    @property
    def busy(self) -> bool:
        return self.running or self.requested


def new_page(browser, **context):
    """A page in a new browser context (its own cookies and Streamlit session) whose runs ``settle`` can follow
    and whose console errors :func:`console_errors` lists."""
    page = browser.new_context(**context).new_page()
    page.runs = Runs(page)
    page.console = []
    page.on(
        "console",
        lambda m: m.type == "error" and page.console.append(f"{m.text} ({m.location.get('url', '')})"),
    )
    page.on("pageerror", lambda error: page.console.append(str(error)))
    return page


def console_errors(page) -> list[str]:
    """The errors in ``page``'s browser console so far, but for the deep-link probe's (``DEEP_LINK_PROBE``)."""
    return [e for e in page.console if not DEEP_LINK_PROBE.search(e)]


def settle(page, timeout: float = 180_000) -> None:
    """Wait until Streamlit has finished the runs the last action asked for, at most ``timeout`` ms (a first page
    trains the models): no run asked for or running for ``QUIET`` s (the browser sends a widget's change a moment
    after the action), then nothing running on screen either (no status widget, no spinner)."""
    runs = page.runs
    deadline = time.monotonic() + timeout / 1000
    quiet_from = time.monotonic()
    while True:
        page.wait_for_timeout(50)  # lets the page's events reach ``runs``
        now = time.monotonic()
        if runs.busy:
            quiet_from = now
        elif now - max(quiet_from, runs.changed) >= QUIET:
            break
        if now > deadline:
            raise AssertionError(f"the app was still running after {timeout / 1000:.0f} s")
    page.wait_for_function(RUN_DONE, timeout=max(1.0, (deadline - time.monotonic()) * 1000))
    page.evaluate("() => new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)))")  # drawn


def until(page, look: Callable[[], T], timeout: float = 10_000) -> T:
    """``look()`` once it is truthy, else what it gives when ``timeout`` ms have passed: for what draws a moment
    after the run that made it (a dataframe's cells, a chart's traces), looked at every 0.1 s."""
    deadline = time.monotonic() + timeout / 1000
    while not (seen := look()) and time.monotonic() < deadline:
        page.wait_for_timeout(100)
    return seen


# An expander opens by growing its height for half a second, its content clipped meanwhile (Streamlit's frontend
# animates the <details> element). Done when the details is open and no longer animated.
_OPENED = "details => details.open && details.getAnimations().length === 0"


def open_expander(page, label: str | re.Pattern[str]):
    """Open the expander labelled ``label`` as a person does, and return its content once it stands still: click
    the label (unless it is open already), then wait until the expander has finished opening. A click on what it
    holds while it still opens can miss: Playwright scrolls the clipped content into the growing box, the content
    slides back as the box grows, and the press and the release land on different elements, of which the browser
    makes no click (seen under load: the press on "Restore it", the release on the select box above it, no run)."""
    expander = page.locator('[data-testid="stExpander"]').filter(has=page.locator("summary").get_by_text(label))
    details = expander.locator("details")
    if not details.evaluate("details => details.open"):
        expander.locator("summary").click()
    page.wait_for_function(_OPENED, arg=details.element_handle(), timeout=30_000)
    return expander.locator('[data-testid="stExpanderDetails"]')
