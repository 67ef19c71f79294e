"""Starting the dashboard as a real server for a browser: shared by the browser test and ``benchmarks/bench_app.py``."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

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


def settle(page, timeout: float = 180_000) -> None:
    """Wait until Streamlit has finished the current run (no running indicator, no spinner), at most ``timeout``
    ms (a first page trains the models). Twice, 0.8 s apart: the running indicator shows a moment after a run
    starts, so one look right after a click can miss it."""
    for pause in (300, 800):
        page.wait_for_timeout(pause)
        page.wait_for_function(
            "() => !document.querySelector('[data-testid=\"stStatusWidget\"]') "
            "&& !document.querySelector('[data-testid=\"stSpinner\"]')",
            timeout=timeout,
        )
    page.wait_for_timeout(300)
