"""Screenshot a recording in rerun's web viewer, in headless Chromium.

Usage::

    uv run python tools/screenshot_recording.py RECORDING.rrd OUT.png
        [--wait 35] [--size 1920x1080] [--chromium chromium]
    uv run python tools/screenshot_recording.py --live "crosswalk --seed 3" OUT.png

With ``--live``, the viewer starts empty and ``sumoshield run ARGS --connect
URL`` streams a run into it while the browser watches (the live path).

Serves the recording with rerun's own web viewer bound to 127.0.0.1 (free
ports), opens it in headless Chromium (Debian's ``chromium``: ``apt-get install
chromium``) with software GL (``--use-angle=swiftshader``), waits ``--wait``
seconds for the viewer's WebAssembly and the recording to load, and takes the
screenshot through the DevTools protocol (a small websocket client below: no
extra dependency). Prints the viewer URL, the wait and the file written.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from sumoshield.record.view import web_command, web_url


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_port(port: int, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port} after {timeout_s:.0f} s")


class DevTools:
    """The least of a websocket client for Chrome's DevTools protocol (RFC 6455)."""

    def __init__(self, ws_url: str) -> None:
        rest = ws_url.removeprefix("ws://")
        hostport, _, path = rest.partition("/")
        host, _, port = hostport.partition(":")
        self.sock = socket.create_connection((host, int(port)), timeout=60)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (
                f"GET /{path} HTTP/1.1\r\nHost: {hostport}\r\nUpgrade: websocket\r\n"
                f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                "Sec-WebSocket-Version: 13\r\n\r\n"
            ).encode()
        )
        head = b""
        while b"\r\n\r\n" not in head:
            head += self.sock.recv(1)
        if b" 101 " not in head.split(b"\r\n")[0]:
            raise ConnectionError(head.decode(errors="replace"))
        self.next_id = 0

    def _send(self, text: str) -> None:
        data = text.encode()
        mask = os.urandom(4)
        n = len(data)
        header = bytes([0x81])
        if n < 126:
            header += bytes([0x80 | n])
        elif n < 1 << 16:
            header += bytes([0x80 | 126]) + struct.pack(">H", n)
        else:
            header += bytes([0x80 | 127]) + struct.pack(">Q", n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(data))
        self.sock.sendall(header + mask + masked)

    def _exact(self, n: int) -> bytes:
        buf = b""
        while len(buf) < n:
            chunk = self.sock.recv(n - len(buf))
            if not chunk:
                raise ConnectionError("DevTools closed the connection")
            buf += chunk
        return buf

    def _recv(self) -> str:
        message = b""
        while True:
            b0, b1 = self._exact(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._exact(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._exact(8))[0]
            message += self._exact(n)
            if b0 & 0x80:
                return message.decode()

    def call(self, method: str, **params: object) -> dict[str, object]:
        self.next_id += 1
        self._send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            reply = json.loads(self._recv())
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return dict(reply.get("result", {}))


def screenshot(
    recording: Path | None,
    out: Path,
    wait_s: float,
    size: tuple[int, int],
    chromium: str,
    live_args: list[str] | None = None,
) -> str:
    """Serve ``recording`` (or stream a live run), open it in headless Chromium,
    save a PNG; returns the URL."""
    web_port, grpc_port, devtools_port = free_port(), free_port(), free_port()
    viewer = subprocess.Popen(
        web_command(recording, web_port, grpc_port),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "RERUN_STRICT": "0"},
    )
    profile = Path(tempfile.mkdtemp(prefix="chromium-profile-"))
    browser = None
    try:
        wait_for_port(web_port, 60)
        wait_for_port(grpc_port, 60)
        url = web_url(web_port, grpc_port)
        browser = subprocess.Popen(
            [
                chromium,
                "--headless=new",
                "--no-sandbox",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--ignore-gpu-blocklist",
                f"--window-size={size[0]},{size[1]}",
                f"--remote-debugging-port={devtools_port}",
                f"--user-data-dir={profile}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        wait_for_port(devtools_port, 60)
        with urllib.request.urlopen(f"http://127.0.0.1:{devtools_port}/json") as resp:
            pages = [t for t in json.load(resp) if t.get("type") == "page"]
        tools = DevTools(str(pages[0]["webSocketDebuggerUrl"]))
        tools.call(
            "Emulation.setDeviceMetricsOverride",
            width=size[0],
            height=size[1],
            deviceScaleFactor=1,
            mobile=False,
        )
        tools.call("Page.navigate", url=url)
        if live_args is not None:
            time.sleep(wait_s / 2)  # the viewer is up before the run starts
            grpc = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
            subprocess.run(
                [sys.executable, "-m", "sumoshield.cli", "run", *live_args, "--connect", grpc],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            time.sleep(wait_s / 2)
        else:
            time.sleep(wait_s)
        shot = tools.call("Page.captureScreenshot", format="png")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(base64.b64decode(str(shot["data"])))
        return url
    finally:
        for proc in (browser, viewer):
            if proc is not None:
                proc.terminate()
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
        shutil.rmtree(profile, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    """Take the screenshot and print what was done."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording", nargs="?", type=Path, help="an .rrd (not with --live)")
    parser.add_argument("out", type=Path)
    parser.add_argument("--live", metavar="RUN_ARGS", help="stream `sumoshield run RUN_ARGS`")
    parser.add_argument("--wait", type=float, default=35.0, help="seconds to let the viewer load")
    parser.add_argument("--size", default="1920x1080", help="window size WIDTHxHEIGHT")
    parser.add_argument("--chromium", default="chromium", help="the Chromium binary")
    args = parser.parse_args(argv)
    if shutil.which(args.chromium) is None:
        print(f"{args.chromium} not found: apt-get install chromium", file=sys.stderr)
        return 2
    if (args.recording is None) == (args.live is None):
        parser.error("give a recording or --live RUN_ARGS")
    width, height = (int(v) for v in args.size.split("x"))
    start = time.perf_counter()
    live = None if args.live is None else args.live.split()
    url = screenshot(args.recording, args.out, args.wait, (width, height), args.chromium, live)
    what = args.recording or f"sumoshield run {args.live} --connect (live)"
    print(f"{what} in rerun's web viewer ({url})")
    print(f"  waited {args.wait:.0f} s, {time.perf_counter() - start:.0f} s in all")
    print(f"  screenshot {args.out} ({width}x{height})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
