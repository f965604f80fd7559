"""A small Chrome DevTools Protocol client: a real headless Chromium, driven over its websocket.

Only what the web-viewer test needs: open a page, evaluate JavaScript, wait for a condition with
a real deadline (polling, not ``--virtual-time-budget``), take a screenshot.
"""

from __future__ import annotations

import base64
import itertools
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """The Chromium executable: ``$TPI_LOGS_CHROMIUM``, else the first on ``PATH``."""
    override = os.environ.get("TPI_LOGS_CHROMIUM")
    if override:
        return override
    return next((found for name in CANDIDATES if (found := shutil.which(name))), None)


QUIET = (
    "--disable-background-networking",
    "--disable-breakpad",
    "--disable-component-update",
    "--disable-default-apps",
    "--disable-extensions",
    "--disable-sync",
    "--disable-features=Translate,OptimizationHints,MediaRouter",
    "--metrics-recording-only",
    "--mute-audio",
)
"""Chromium's background work that a test page never needs (puppeteer's defaults do the same)."""


class Browser:
    """Headless Chromium with one page; use as a context manager (the browser is stopped).

    The window is small (800 x 500 by default): the page is drawn by a software rasterizer
    (SwiftShader), whose CPU grows with the pixels of every frame the viewer renders while it
    loads, and 800 x 500 still shows every panel of the viewer's layout.
    """

    def __init__(self, executable: str, *, size: tuple[int, int] = (800, 500)) -> None:
        self.profile = tempfile.mkdtemp(prefix="tpi-logs-chromium-")
        self.process = subprocess.Popen(
            [
                executable,
                "--headless=new",
                "--no-sandbox",
                "--no-first-run",
                *QUIET,
                "--disable-gpu",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--remote-debugging-port=0",
                f"--user-data-dir={self.profile}",
                f"--window-size={size[0]},{size[1]}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self.ids = itertools.count(1)
        self.socket = None
        try:
            self.socket = self._connect()
        except BaseException:
            self.close()
            raise

    def _connect(self):
        import websocket

        active = Path(self.profile) / "DevToolsActivePort"
        deadline = time.monotonic() + 60
        while not active.exists() or len(active.read_text().split()) < 2:
            if time.monotonic() > deadline or self.process.poll() is not None:
                raise RuntimeError("chromium did not open its DevTools port")
            time.sleep(0.1)
        port = active.read_text().split()[0]
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
            pages = [t for t in json.load(r) if t["type"] == "page"]
        return websocket.create_connection(pages[0]["webSocketDebuggerUrl"], timeout=30)

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """Send one command and wait for its answer (events in between are dropped)."""
        ident = next(self.ids)
        self.socket.send(json.dumps({"id": ident, "method": method, "params": params}))
        while True:
            reply = json.loads(self.socket.recv())
            if reply.get("id") == ident:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]

    def open(self, url: str) -> None:
        self.call("Page.enable")
        self.call("Page.navigate", url=url)

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression (promises awaited), ``None`` on an exception."""
        result = self.call(
            "Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True
        )
        return None if "exceptionDetails" in result else result["result"].get("value")

    def wait_for(self, expression: str, timeout: float, interval: float = 1.0) -> Any:
        """Poll ``expression`` until it is truthy; its value, or ``None`` after ``timeout`` s."""
        import websocket

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                value = self.evaluate(expression)
            except websocket.WebSocketTimeoutException:  # the page is busy (loading, drawing)
                continue
            if value:
                return value
            time.sleep(interval)
        return None

    def screenshot(self, path: Path, *, timeout: float = 120) -> Path:
        import websocket

        deadline = time.monotonic() + timeout
        while True:
            try:
                data = self.call("Page.captureScreenshot", format="png")["data"]
                break
            except websocket.WebSocketTimeoutException:
                if time.monotonic() > deadline:
                    raise
        Path(path).write_bytes(base64.b64decode(data))
        return Path(path)

    def close(self) -> None:
        if self.socket is not None:
            self.socket.close()
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
