"""Screenshot a recording in rerun's web viewer, in headless Chromium.

Usage::

    uv run python tools/screenshot_recording.py RECORDING.rrd OUT.png
        [--at SECONDS] [--timeout 120] [--size 1920x1080] [--chromium chromium]
    uv run python tools/screenshot_recording.py --live "crosswalk --seed 3" OUT.png

With ``--live``, the viewer starts empty and ``sumoshield run ARGS --connect
URL`` streams a run into it while the browser watches (the live path).

Serves the recording with rerun's own web viewer bound to 127.0.0.1 (free
ports), opens it in headless Chromium (Debian's ``chromium``: ``apt-get install
chromium``) with software GL (``--use-angle=swiftshader``), and takes the
screenshot through the DevTools protocol (a small websocket client below: no
extra dependency).

No fixed wait: the page is polled until the viewer has started
(``window._handle``, set by rerun's ``index.html``) and its state (read off the
page) holds the recording's ``sim_time`` timeline up to the recording's last
time (for ``--live``, until that end has stopped moving for :data:`SETTLE_S`);
then a few frames are let through for the views to draw. ``--at SECONDS`` puts
the time cursor there by clicking in the time panel and reading the cursor
back (rerun's blueprint has no field for the cursor); without it, the
recording's own blueprint decides. Prints the viewer URL, the time it took to
load, the simulation time shown and the file written.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from sumoshield.record.paths import SIM_TIME
from sumoshield.record.view import web_command, web_url

SETTLE_S = 2.0
"""How long the viewer's state must stay the same to count as loaded."""

POLL_S = 0.25
"""Time between two polls of the page."""

DRAW_FRAMES = 10
"""Animation frames let through after loading, for the views to draw."""

TIME_STRIP_FROM_BOTTOM_PX = 14
"""Height above the page's bottom of the collapsed time panel's strip (rerun 0.41)."""
"""Animation frames let through after loading, for the views to draw."""

STATE_JS = """(() => {
  const h = window._handle;
  if (!h) return "";
  try { return Array.from(h.viewer_state(), b => String.fromCharCode(b)).join(""); }
  catch (e) { return ""; }
})()"""
"""The viewer's encoded state (GetStateResponse) as a string, or "" before it started."""

FRAMES_JS = """new Promise(done => {
  let n = %d;
  const tick = () => (--n <= 0 ? done(true) : requestAnimationFrame(tick));
  requestAnimationFrame(tick);
})"""


def stop(proc: subprocess.Popen[bytes], group: bool = False) -> None:
    """End a process this tool started (with ``group``, its whole process group:
    the viewer's wrapper and rerun's binary under it)."""
    try:
        if group:
            os.killpg(proc.pid, signal.SIGTERM)
        else:
            proc.terminate()
        proc.wait(timeout=10)
    except ProcessLookupError:
        return
    except subprocess.TimeoutExpired:
        if group:
            os.killpg(proc.pid, signal.SIGKILL)
        else:
            proc.kill()
        proc.wait(timeout=10)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_port(port: int, timeout_s: float, proc: subprocess.Popen[bytes] | None = None) -> None:
    """Wait until something listens on ``port``; fail early if ``proc`` (meant to) exits."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(
                f"{proc.args[0]} exited with status {proc.returncode} before listening on "
                f"127.0.0.1:{port} (under a `ulimit -v` cap Chromium cannot start: it reserves "
                "tens of GB of address space)"
            )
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


def evaluate(tools: DevTools, expression: str) -> object:
    """The value of a JavaScript expression in the page (promises awaited)."""
    reply = tools.call(
        "Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True
    )
    result = reply.get("result")
    return result.get("value") if isinstance(result, dict) else None


def _fields(data: bytes) -> list[tuple[int, int | bytes]]:
    """The top-level fields of a protobuf message: (number, varint or bytes)."""
    out: list[tuple[int, int | bytes]] = []
    i = 0

    def varint() -> int:
        nonlocal i
        value = shift = 0
        while True:
            b = data[i]
            i += 1
            value |= (b & 0x7F) << shift
            shift += 7
            if not b & 0x80:
                return value

    while i < len(data):
        key = varint()
        number, wire = key >> 3, key & 7
        if wire == 0:
            out.append((number, varint()))
        elif wire == 2:
            n = varint()
            out.append((number, data[i : i + n]))
            i += n
        elif wire in (1, 5):
            i += 8 if wire == 1 else 4
        else:
            raise ValueError(f"wire type {wire}")
    return out


def _timeline_messages(state: bytes, timeline: str) -> list[dict[int, int | bytes]]:
    """Every message of the viewer's encoded state that names ``timeline``.

    The state (rerun's ``GetStateResponse``) gives each recording's timelines
    as ``{1: {1: name}, 2: type, 3: {1: start, 2: end}}`` and its time cursor
    as ``{1: {1: name}, 2: type, 3: {1: time}}``; found here by the name,
    without the schema (read off a state dump of rerun 0.41's web viewer).
    """
    name = timeline.encode()
    found: list[dict[int, int | bytes]] = []
    stack = [state]
    while stack:
        fields = _safe_fields(stack.pop())
        values = dict(fields)
        head = values.get(1)
        if isinstance(head, bytes) and dict(_safe_fields(head)).get(1) == name:
            found.append(values)
        stack.extend(v for _, v in fields if isinstance(v, bytes) and len(v) > 2)
    return found


def timeline_end(state: bytes, timeline: str) -> int | None:
    """The last time the viewer holds on ``timeline``, from its encoded state."""
    for values in _timeline_messages(state, timeline):
        span = values.get(3)
        if isinstance(span, bytes):
            end = dict(_safe_fields(span)).get(2)
            if isinstance(end, int):
                return end
    return None


def time_cursor(state: bytes, timeline: str) -> int | None:
    """Where the viewer's time cursor is on ``timeline`` (None: on another one)."""
    for values in _timeline_messages(state, timeline):
        span = values.get(3)
        if isinstance(span, bytes):
            fields = dict(_safe_fields(span))
            if 2 not in fields and isinstance(fields.get(1), int):
                return int(fields[1])  # type: ignore[arg-type]
    return None


def _safe_fields(data: bytes) -> list[tuple[int, int | bytes]]:
    try:
        return _fields(data)
    except (ValueError, IndexError):
        return []


def wait_until_loaded(
    tools: DevTools, timeline: str, timeout_s: float, expected_end: int | None = None
) -> float:
    """Poll the page until the viewer holds the recording's data.

    Loaded means: the viewer has started (``window._handle``), its state has
    ``timeline``, and the last time it holds there is ``expected_end`` (the
    recording's own last time, when known) or, for a live stream, has stayed
    the same for :data:`SETTLE_S`. Then a few frames are let through to draw.

    Returns:
        The seconds it took.

    Raises:
        TimeoutError: If the viewer has not loaded within ``timeout_s``.
    """
    start = time.monotonic()
    last: int | None = None
    since = start
    while time.monotonic() < start + timeout_s:
        state = evaluate(tools, STATE_JS)
        now = time.monotonic()
        end = timeline_end(state.encode("latin-1"), timeline) if isinstance(state, str) else None
        if end != last:
            last, since = end, now
        if end is not None and (
            end == expected_end if expected_end is not None else now - since >= SETTLE_S
        ):
            evaluate(tools, FRAMES_JS % DRAW_FRAMES)
            return now - start
        time.sleep(POLL_S)
    raise TimeoutError(
        f"the viewer did not load the recording's {timeline!r} timeline "
        f"(up to {expected_end}) within {timeout_s:.0f} s (last seen: {last})"
    )


def _cursor_s(tools: DevTools) -> float | None:
    state = evaluate(tools, STATE_JS)
    if not isinstance(state, str):
        return None
    t = time_cursor(state.encode("latin-1"), SIM_TIME)
    return None if t is None else t / 1e9


def _click(tools: DevTools, x: float, y: float) -> None:
    for kind in ("mousePressed", "mouseReleased"):
        tools.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)
    evaluate(tools, FRAMES_JS % 3)


PLAY_BUTTON_X_PX = 26
"""x of the time panel's play/pause button, the strip's first control (rerun 0.41)."""


def _playing(tools: DevTools) -> bool:
    """Whether the viewer is playing: its time cursor moves while frames pass."""
    before = _cursor_s(tools)
    time.sleep(1.0)  # playback follows the wall clock
    evaluate(tools, FRAMES_JS % 2)
    return _cursor_s(tools) != before


def pause(tools: DevTools, size: tuple[int, int]) -> None:
    """Stop playback (a recording with an intervention opens playing it in a loop,
    which would pull a clicked cursor back into the loop): its play/pause button.

    Raises:
        RuntimeError: If it still plays after the click.
    """
    if _playing(tools):
        _click(tools, PLAY_BUTTON_X_PX, size[1] - TIME_STRIP_FROM_BOTTOM_PX)
        if _playing(tools):
            raise RuntimeError("the viewer keeps playing after a click on its pause button")


def seek(tools: DevTools, at_s: float, size: tuple[int, int], tolerance_s: float = 0.3) -> float:
    """Put the viewer's time cursor at ``at_s`` on ``sim_time``; returns where it is.

    rerun's blueprint has no field for the time cursor, and its web viewer takes
    no time from the page URL for a recording it streams, so this clicks in the
    time panel's strip (the bottom row of the page) like a user, after pausing
    playback (:func:`pause`): two clicks
    find how x maps onto time, a third (and a fourth to correct) lands on
    ``at_s``, each read back from the viewer's state.

    Raises:
        RuntimeError: If the cursor cannot be read or does not land near ``at_s``.
    """
    width, height = size
    pause(tools, size)
    y = height - TIME_STRIP_FROM_BOTTOM_PX
    xs = [width * 0.35, width * 0.65]
    ts: list[float] = []
    for x in xs:
        _click(tools, x, y)
        t = _cursor_s(tools)
        if t is None:
            raise RuntimeError("the viewer's time cursor is not on sim_time after a click")
        ts.append(t)
    if ts[1] == ts[0]:
        raise RuntimeError(f"clicks in the time panel did not move the cursor ({ts[0]:.1f} s)")
    for _ in range(3):
        slope = (xs[1] - xs[0]) / (ts[1] - ts[0])
        x = xs[1] + (at_s - ts[1]) * slope
        _click(tools, x, y)
        t = _cursor_s(tools)
        if t is None:
            raise RuntimeError("the viewer's time cursor is not on sim_time after a click")
        if abs(t - at_s) <= tolerance_s:
            return t
        xs, ts = [xs[1], x], [ts[1], t]
    raise RuntimeError(f"the time cursor landed at {t:.2f} s, not {at_s:.2f} s")


def recording_end(path: Path, timeline: str) -> int | None:
    """The last time of ``timeline`` in a recording (nanoseconds or sequence)."""
    from rerun.chunk import RrdReader

    end: int | None = None
    for chunk in RrdReader(path).stream():
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if timeline not in batch.schema.names or not batch.num_rows:
            continue
        values = batch.column(timeline).cast("int64").to_pylist()
        top = max(v for v in values if v is not None)
        end = top if end is None else max(end, top)
    return end


def screenshot(
    recording: Path | None,
    out: Path,
    timeout_s: float,
    size: tuple[int, int],
    chromium: str,
    live_args: list[str] | None = None,
    at_s: float | None = None,
) -> tuple[str, float, float | None]:
    """Serve ``recording`` (or stream a live run), open it in headless Chromium,
    put the time cursor at ``at_s`` if given, save a PNG; returns the URL, the
    seconds the viewer took to load and the simulation time shown."""
    web_port, grpc_port, devtools_port = free_port(), free_port(), free_port()
    viewer = subprocess.Popen(
        web_command(recording, web_port, grpc_port),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "RERUN_STRICT": "0"},
        start_new_session=True,  # `python -m rerun` runs rerun's binary as a child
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
        wait_for_port(devtools_port, timeout_s, browser)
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
            # The viewer is up before the run starts.
            end = time.monotonic() + timeout_s
            while not evaluate(tools, "!!window._handle") and time.monotonic() < end:
                time.sleep(POLL_S)
            grpc = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
            subprocess.run(
                [sys.executable, "-m", "sumoshield.cli", "run", *live_args, "--connect", grpc],
                check=True,
                stdout=subprocess.DEVNULL,
            )
        expected = None if recording is None else recording_end(recording, SIM_TIME)
        loaded_s = wait_until_loaded(tools, SIM_TIME, timeout_s, expected)
        shown_s = _cursor_s(tools) if at_s is None else seek(tools, at_s, size)
        shot = tools.call("Page.captureScreenshot", format="png")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(base64.b64decode(str(shot["data"])))
        return url, loaded_s, shown_s
    finally:
        for proc in (browser, viewer):
            if proc is not None:
                stop(proc, group=proc is viewer)
        shutil.rmtree(profile, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    """Take the screenshot and print what was done."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording", nargs="?", type=Path, help="an .rrd (not with --live)")
    parser.add_argument("out", type=Path)
    parser.add_argument("--live", metavar="RUN_ARGS", help="stream `sumoshield run RUN_ARGS`")
    parser.add_argument(
        "--at",
        type=float,
        metavar="SECONDS",
        help="open at this simulation time (default: where the recording opens)",
    )
    parser.add_argument(
        "--timeout", type=float, default=120.0, help="seconds to wait for the viewer at most"
    )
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
    url, loaded_s, shown_s = screenshot(
        args.recording, args.out, args.timeout, (width, height), args.chromium, live, args.at
    )
    what = args.recording or f"sumoshield run {args.live} --connect (live)"
    print(f"{what} in rerun's web viewer ({url})")
    print(f"  loaded after {loaded_s:.1f} s of polling, {time.perf_counter() - start:.0f} s in all")
    shown = "not on sim_time" if shown_s is None else f"{shown_s:.2f} s"
    print(f"  time cursor at {shown} of simulation time")
    print(f"  screenshot {args.out} ({width}x{height})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
