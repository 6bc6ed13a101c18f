#!/usr/bin/env python3
"""The web route in a real browser: serve a recording with ``arlkit view --web``, load it in
headless Chromium and save a PNG of what the page shows.

    python scripts/screenshot_web.py RUN.rrd OUT.png [--step K] [--size 1600x1000] [--max-width PX]

Needs Debian's ``chromium`` (``apt-get install -y chromium``; ``--chromium PATH`` for another
build). The page is Rerun's web viewer (WebAssembly, drawn with WebGL on SwiftShader, the
software renderer Chromium ships); the script drives the browser over the DevTools protocol
on a pipe (``--remote-debugging-pipe``: no port, no extra package), waits until two screenshots
a few seconds apart are the same (the page has loaded and drawn everything), and writes the
last one. ``--step K`` and the layout are as in ``scripts/screenshot_viewer.py`` (the
recording cut at the end of step K; the recorder's blueprint with its side panels folded,
written into the served copy of the recording). Both servers listen on 127.0.0.1 only, on free ports.
It takes 20-60 s on a software renderer.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from screenshot_viewer import _fail, downscale, prepare  # noqa: E402

#: Flags that work on these machines (headless, no sandbox as root, nothing fetched from the
#: network), plus SwiftShader for WebGL without a GPU.
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--hide-scrollbars", "--mute-audio"]


def find_chromium(explicit: str | None = None) -> str | None:
    if explicit:
        return explicit if shutil.which(explicit) or os.path.exists(explicit) else None
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class DevTools:
    """The Chrome DevTools protocol over ``--remote-debugging-pipe`` (fd 3: commands in,
    fd 4: replies and events out; each message is JSON followed by a NUL byte)."""

    def __init__(self, chromium: str, profile: str, size: tuple[int, int], log):
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()

        def child_fds():
            os.dup2(to_chrome_r, 3)
            os.dup2(from_chrome_w, 4)
            os.setsid()  # its own process group: stopped as a whole

        self.proc = subprocess.Popen(
            [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "--remote-debugging-pipe",
             f"--window-size={size[0]},{size[1]}", "about:blank"],
            preexec_fn=child_fds, pass_fds=(3, 4), stdin=subprocess.DEVNULL, stdout=log, stderr=log)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buf = b""
        self._id = 0

    def call(self, method: str, params: dict | None = None, session: str | None = None, timeout: float = 60.0):
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_chrome, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            while b"\0" in self._buf:
                raw, self._buf = self._buf.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error'].get('message')}")
                    return reply.get("result", {})
            ready, _, _ = select.select([self._from_chrome], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                break
            chunk = os.read(self._from_chrome, 1 << 20)
            if not chunk:
                raise RuntimeError("Chromium closed the DevTools pipe (see its log)")
            self._buf += chunk
        raise TimeoutError(f"{method}: no reply within {timeout:g}s")

    def close(self):
        for fd in (self._to_chrome, self._from_chrome):
            try:
                os.close(fd)
            except OSError:
                pass
        _stop(self.proc)


def _stop(proc: subprocess.Popen):
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except (ProcessLookupError, PermissionError):
            proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _wait_http(url: str, proc: subprocess.Popen, timeout: float):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            _fail(f"arlkit view --web exited with {proc.returncode} before serving the page")
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.3)
    _fail(f"the web viewer did not answer at {url} within {timeout:g}s")


def screenshot(recording: Path, out: Path, *, step: int | None = None, size=(1600, 1000), chromium: str,
               timeout: float = 180.0, settle: float = 4.0) -> dict:
    """Serve ``recording`` with ``arlkit view --web``, load it in headless Chromium and write
    the page to ``out``. Returns ``{"url", "seconds", "shots"}``."""
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="arlkit-web-shot-") as tmp:
        tmp = Path(tmp)
        rec_path, _ = prepare(recording, step, tmp, embed=True)
        port, grpc = _free_port(), _free_port()
        log = open(tmp / "servers.log", "wb")
        viewer = subprocess.Popen([sys.executable, "-m", "arlkit.cli", "view", str(rec_path), "--web", "--port",
                                   str(port), "--grpc-port", str(grpc)],
                                  stdin=subprocess.DEVNULL, stdout=log, stderr=log, start_new_session=True)
        browser = None
        try:
            _wait_http(f"http://127.0.0.1:{port}/", viewer, 60)
            url = f"http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy"
            browser = DevTools(chromium, str(tmp / "profile"), size, log)
            target = browser.call("Target.createTarget", {"url": "about:blank"})["targetId"]
            session = browser.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            browser.call("Emulation.setDeviceMetricsOverride",
                         {"width": size[0], "height": size[1], "deviceScaleFactor": 1, "mobile": False}, session)
            browser.call("Page.navigate", {"url": url}, session)
            previous, shots = None, 0
            while True:
                time.sleep(settle)
                png = base64.b64decode(browser.call("Page.captureScreenshot", {"format": "png"}, session)["data"])
                shots += 1
                if png == previous and shots >= 3:
                    break
                previous = png
                if time.monotonic() - started > timeout:
                    _fail(f"the page did not settle within {timeout:g}s ({shots} screenshots)")
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_bytes(png)
        finally:
            if browser is not None:
                browser.close()
            _stop(viewer)
            log.close()
    return {"url": url, "seconds": round(time.monotonic() - started, 1), "shots": shots}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("recording", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--step", type=int, default=None, help="show the run as it was at the end of this real step")
    ap.add_argument("--size", default="1600x1000", help="page size in pixels (default 1600x1000)")
    ap.add_argument("--max-width", type=int, default=None, help="downscale the PNG to at most this many pixels wide")
    ap.add_argument("--chromium", default=None, help="the browser binary (default: chromium on PATH)")
    ap.add_argument("--timeout", type=float, default=180.0, help="seconds to wait for the page (default 180)")
    args = ap.parse_args(argv)
    if not args.recording.exists():
        _fail(f"no such recording: {args.recording}")
    chromium = find_chromium(args.chromium)
    if chromium is None:
        _fail("chromium not found: apt-get install -y chromium (or give --chromium PATH)")
    try:
        w, h = (int(x) for x in args.size.lower().split("x"))
    except ValueError:
        _fail(f"--size must be WIDTHxHEIGHT, got {args.size!r}")
    info = screenshot(args.recording, args.out.resolve(), step=args.step, size=(w, h), chromium=chromium,
                      timeout=args.timeout)
    downscale(args.out, args.max_width)
    print(f"wrote {args.out} ({info['shots']} screenshots, {info['seconds']} s; page {info['url']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
