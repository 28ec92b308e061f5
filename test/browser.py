"""A real headless Chromium (Debian's ``chromium``) driven over the DevTools protocol: open a page, take
screenshots until a predicate on the pixels holds. Used by the browser tests of the trial viewer."""

from __future__ import annotations

import base64
import io
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-unsafe-swiftshader"]


def chromium_path() -> str | None:
    """The chromium executable, None when it is not installed."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


class Browser:
    """One headless Chromium with a fresh profile, a window of ``size`` (width, height) [px]."""

    def __init__(self, size: tuple[int, int] = (1280, 800)) -> None:
        exe = chromium_path()
        if exe is None:
            raise RuntimeError("chromium not found: scripts/setup.sh installs it (apt-get install chromium)")
        self._profile = tempfile.TemporaryDirectory(prefix="eda_ros_chromium_")
        self.proc = subprocess.Popen(
            [exe, *FLAGS, f"--user-data-dir={self._profile.name}", f"--window-size={size[0]},{size[1]}",
             "--remote-debugging-port=0", "--remote-debugging-address=127.0.0.1", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        port_file = Path(self._profile.name) / "DevToolsActivePort"
        for _ in range(300):
            if port_file.is_file() and port_file.read_text().strip():
                break
            if self.proc.poll() is not None:
                raise RuntimeError(f"chromium exited with {self.proc.returncode}")
            time.sleep(0.1)
        self.port = int(port_file.read_text().split()[0])
        self._ws = None
        self._id = 0
        self.events: list[str] = []  # DevTools events seen, in order

    def _page_ws(self) -> str:
        with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/json/list", timeout=10) as r:
            targets = json.loads(r.read())
        return next(t["webSocketDebuggerUrl"] for t in targets if t["type"] == "page")

    def call(self, method: str, **params: object) -> dict:
        """One DevTools command on the page; returns its result."""
        from websockets.sync.client import connect

        if self._ws is None:
            self._ws = connect(self._page_ws(), max_size=64 * 2**20, open_timeout=20)
        self._id += 1
        self._ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            msg = json.loads(self._ws.recv(timeout=60))
            if "method" in msg:
                self.events.append(msg["method"])
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    def open(self, url: str, timeout: float = 60.0) -> None:
        """Navigate to ``url`` and wait for its load event (at most ``timeout`` [s])."""
        self.call("Page.enable")
        self.events.clear()
        self.call("Page.navigate", url=url)
        deadline = time.monotonic() + timeout
        while "Page.loadEventFired" not in self.events:
            if time.monotonic() > deadline:
                raise RuntimeError(f"{url}: no load event within {timeout} s")
            self.call("Runtime.evaluate", expression="1")
            time.sleep(0.1)

    def screenshot(self) -> NDArray[np.uint8]:
        """The page as (H, W, 3) RGB."""
        from PIL import Image

        data = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))

    def screenshot_until(self, done: Callable[[NDArray[np.uint8]], bool], attempts: int = 60,
                         pause: float = 1.0) -> NDArray[np.uint8]:
        """Screenshots ``pause`` [s] apart until ``done(image)``, at most ``attempts``; the last one."""
        img = self.screenshot()
        for _ in range(attempts):
            if done(img):
                break
            time.sleep(pause)
            img = self.screenshot()
        return img

    def close(self) -> None:
        """Quit chromium and its helper processes (its own process group), then remove its profile."""
        if self._ws is not None:
            self._ws.close()
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        try:  # helpers (renderer, crashpad) that outlive the browser still write into the profile
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        for _ in range(50):
            try:
                shutil.rmtree(self._profile.name)
                break
            except FileNotFoundError:
                break
            except OSError:  # a file written while the tree was removed: once more
                time.sleep(0.1)
        self._profile.cleanup()
