"""Checks made before a run streams to a rerun viewer (``run --connect`` / ``--spawn``).

rerun's gRPC sink does not fail when nothing listens: it retries in the background
for seconds, prints its own WARN and ERROR lines, and ends the run with a Python
traceback (``RuntimeError: gRPC has been unable to connect``) long after the run
began. These checks look first, in well under a second, and refuse with one line
that names what to start.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from typing import IO, NoReturn
from urllib.parse import urlsplit

from sumoshield.record.view import GRPC_PORT, RecordingError, has_display

VIEWER_SCHEMES = ("rerun+http", "rerun+https", "rerun")
"""URL schemes of a viewer's gRPC address (``rerun+http://HOST:PORT/proxy``)."""
PROBE_TIMEOUT_S = 1.0
"""How long to wait for a TCP connection to a viewer's port."""
SPAWN_WAIT_S = 10.0
"""How long a viewer started by ``--spawn`` may take to listen on its port (it
fails faster when it exits, as without a usable display)."""

SPAWN_SETTLE_S = 1.5
"""How long a spawned viewer that listens is watched for an early exit."""


def viewer_address(url: str) -> tuple[str, int]:
    """``(host, port)`` of a viewer's gRPC URL.

    Raises:
        RecordingError: If ``url`` is not a ``rerun+http://HOST:PORT/proxy`` address.
    """
    parts = urlsplit(url)
    try:
        port = parts.port
    except ValueError:
        port = -1
    if parts.scheme not in VIEWER_SCHEMES or not parts.hostname or port == -1:
        raise RecordingError(
            f"--connect must be a rerun viewer's address like "
            f"rerun+http://127.0.0.1:{GRPC_PORT}/proxy. Got {url!r} instead."
        )
    return parts.hostname, GRPC_PORT if port is None else port


def listening(host: str, port: int, timeout_s: float = PROBE_TIMEOUT_S) -> str | None:
    """None if something accepts TCP connections at ``host:port``, else why not."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return None
    except OSError as exc:
        return exc.strerror or type(exc).__name__


def check_viewer(url: str) -> None:
    """Refuse ``--connect URL`` when no viewer listens there.

    Raises:
        RecordingError: Naming the address and what to start.
    """
    host, port = viewer_address(url)
    why = listening(host, port)
    if why is not None:
        raise RecordingError(
            f"No rerun viewer listening on {host}:{port} ({why}); start one with `rerun` "
            "(or, without a display, `rerun --serve-web --bind 127.0.0.1`) first, or drop "
            "--connect "
            "(--record PATH.rrd writes a file to open later)."
        )


def check_spawn(env: Mapping[str, str]) -> None:
    """Refuse ``--spawn`` where no native viewer can open (no display).

    Raises:
        RecordingError: Saying what to use instead.
    """
    if not has_display(env):
        raise RecordingError(
            "--spawn opens a native rerun viewer, but there is no display here (DISPLAY and "
            "WAYLAND_DISPLAY are unset); use --record PATH.rrd and `sumoshield view --web "
            "PATH.rrd`, or --connect to a viewer started elsewhere."
        )


def spawn_viewer(port: int = GRPC_PORT, wait_s: float = SPAWN_WAIT_S) -> None:
    """Start a native rerun viewer listening on ``port`` (unless one already does).

    Started here rather than with ``rr.spawn``: its output goes to a temporary file,
    not the terminal, and a viewer that exits at once (no usable display) is one
    line naming its error, not a six-second wait and a traceback later.

    Raises:
        RecordingError: If the viewer exits or does not listen within ``wait_s``.
    """
    if listening("127.0.0.1", port, timeout_s=0.2) is None:
        return  # a viewer is there already: stream to it
    log = tempfile.TemporaryFile()  # noqa: SIM115 (the viewer writes to it after we return)
    proc = subprocess.Popen(
        [sys.executable, "-m", "rerun", "--port", str(port), "--hide-welcome-screen"],
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=log,
        start_new_session=True,  # it outlives the run: the user looks at it afterwards
    )
    deadline = time.monotonic() + wait_s
    while listening("127.0.0.1", port, timeout_s=0.2) is not None:
        code = proc.poll()
        if code is not None or time.monotonic() > deadline:
            if code is None:
                proc.kill()
            _spawn_failed(log, code, wait_s)
        time.sleep(0.1)
    # A viewer may listen before it opens its window, and exit then (no usable
    # display): watch it a little longer.
    settle = time.monotonic() + SPAWN_SETTLE_S
    while time.monotonic() < settle:
        code = proc.poll()
        if code is not None:
            _spawn_failed(log, code, wait_s)
        time.sleep(0.1)


def _spawn_failed(log: IO[bytes], code: int | None, wait_s: float) -> NoReturn:
    """The one line for a spawned viewer that exited (``code``) or never listened."""
    log.seek(0)
    lines = [ln.strip() for ln in log.read().decode(errors="replace").splitlines()]
    errors = [ln for ln in lines if "rror" in ln] or lines or ["no output"]
    state = (
        f"exited with status {code}" if code is not None else f"not listening after {wait_s:g} s"
    )
    raise RecordingError(
        f"The rerun viewer --spawn started {state} ({errors[-1]}); use --record "
        "PATH.rrd and `sumoshield view`, or --connect to a viewer started elsewhere."
    )
