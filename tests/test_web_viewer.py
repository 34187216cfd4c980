"""The served web viewer in a real browser: headless Chromium loads `impactlog demo --serve` (dark theme) and draws
the robot."""

from __future__ import annotations

import asyncio
import base64
import io
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
LOAD_TIMEOUT_S = 150.0  # the page downloads the viewer's WebAssembly bundle, then the recording

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        CHROMIUM is None,
        reason="no Chromium for the browser test: install Debian's package (apt-get install -y chromium)",
    ),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _robot_drawn(png: bytes) -> tuple[bool, float, float]:
    """Whether the left 3-D view shows the robot: a uniform background (dark or light theme) with grey link
    pixels in its middle that stand out from it by more than 60 levels."""
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    h, w, _ = rgb.shape
    region = rgb[int(0.25 * h) : int(0.9 * h), int(0.04 * w) : int(0.26 * w)]
    level = region.mean(axis=2)
    background = float(np.median(level))
    plain = (np.abs(level - background) < 12).mean()  # the 3-D view's background (grid lines aside)
    spread = region.max(axis=2) - region.min(axis=2)
    grey = ((np.abs(level - background) > 60) & (spread < 40)).mean()  # the robot's links: grey, unlike the UI
    return bool(plain > 0.3 and grey > 0.03), float(plain), float(grey)


async def _screenshot_until_drawn(ws_url: str, url: str, deadline: float) -> tuple[bytes, str]:
    import websockets

    async with websockets.connect(ws_url, max_size=None) as ws:
        ident = 0

        async def call(method: str, **params: object) -> dict:
            nonlocal ident
            ident += 1
            await ws.send(json.dumps({"id": ident, "method": method, "params": params}))
            while True:
                msg = json.loads(await ws.recv())
                if msg.get("id") == ident:
                    return msg

        await call("Emulation.setDeviceMetricsOverride", width=1600, height=1000, deviceScaleFactor=1, mobile=False)
        await call("Page.navigate", url=url)
        png, why = b"", "no screenshot taken"
        while time.monotonic() < deadline:
            await asyncio.sleep(5)
            shot = await call("Page.captureScreenshot", format="png")
            png = base64.b64decode(shot["result"]["data"])
            drawn, light, grey = _robot_drawn(png)
            why = f"background {light:.0%}, robot grey {grey:.1%} of the 3-D view's middle"
            if drawn:
                return png, why
        return png, why


def test_served_demo_draws_the_robot_in_chromium(tmp_path: Path) -> None:
    """`impactlog demo --serve` on 127.0.0.1: Chromium opens the printed URL and the 3-D view shows the robot."""
    web, grpc, devtools = _free_port(), _free_port(), _free_port()
    exe = Path(sys.executable).with_name("impactlog")
    demo = subprocess.Popen(
        [str(exe), "demo", "--serve", "--web-port", str(web), "--grpc-port", str(grpc)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    profile = tempfile.mkdtemp(prefix="chromium-", dir=tmp_path)
    browser = None
    try:
        assert demo.stdout is not None
        url = None
        start = time.monotonic()
        while url is None and time.monotonic() - start < 60:
            line = demo.stdout.readline()
            if not line:
                break
            found = re.search(r"open (http://127\.0\.0\.1:\d+/\S+)", line)
            url = found.group(1) if found else None
        assert url is not None, "demo --serve printed no web-viewer URL"
        assert f":{web}/" in url
        browser = subprocess.Popen(
            [
                str(CHROMIUM),
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                f"--user-data-dir={profile}",
                f"--remote-debugging-port={devtools}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        ws_url = None
        for _ in range(100):
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{devtools}/json", timeout=2) as r:
                    pages = [p for p in json.load(r) if p.get("type") == "page"]
                if pages:
                    ws_url = pages[0]["webSocketDebuggerUrl"]
                    break
            except OSError:
                pass
            time.sleep(0.2)
        assert ws_url is not None, "Chromium's DevTools endpoint did not answer"
        png, why = asyncio.run(_screenshot_until_drawn(ws_url, url, time.monotonic() + LOAD_TIMEOUT_S))
        (tmp_path / "web.png").write_bytes(png)
        drawn, _, _ = _robot_drawn(png)
        assert drawn, (
            f"the web viewer showed no robot within {LOAD_TIMEOUT_S:.0f} s ({why}); see {tmp_path / 'web.png'}"
        )
    finally:
        if browser is not None:
            browser.kill()
            browser.wait()
        if demo.poll() is None:
            os.killpg(demo.pid, signal.SIGINT)
            try:
                demo.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(demo.pid, signal.SIGKILL)
                demo.wait()


def test_robot_detector_tells_a_blank_page_from_the_robot() -> None:
    """The pixel check refuses a blank page and a uniform loading screen in either theme (so the browser test can
    fail) and accepts a grey body on a dark or light background."""
    from PIL import Image

    def png_of(array: np.ndarray) -> bytes:
        out = io.BytesIO()
        Image.fromarray(array.astype(np.uint8)).save(out, format="PNG")
        return out.getvalue()

    for background, body in ((250, 150), (15, 200)):
        blank = np.full((1000, 1600, 3), background)
        robot = blank.copy()
        robot[400:800, 150:300] = body  # a grey body in the 3-D view's middle
        assert not _robot_drawn(png_of(blank))[0]
        assert _robot_drawn(png_of(robot))[0]
    noise = np.random.default_rng(0).integers(0, 256, size=(1000, 1600, 3))
    assert not _robot_drawn(png_of(noise))[0]
