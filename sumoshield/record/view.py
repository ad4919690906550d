"""``sumoshield view``: open a recording in the rerun viewer, or say how to."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path

from sumoshield.errors import SumoShieldError


class RecordingError(SumoShieldError):
    """A recording cannot be written or opened."""


def has_display(env: Mapping[str, str]) -> bool:
    """Whether a graphical session is available (X11 or Wayland)."""
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


WEB_PORT = 9090
"""Port of the web viewer ``view --web`` serves (rerun's default)."""
GRPC_PORT = 9876
"""Port of the gRPC server the web viewer reads the recording from (rerun's default)."""


def web_url(web_port: int = WEB_PORT, grpc_port: int = GRPC_PORT) -> str:
    """The address to open in a browser for ``view --web``."""
    return f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp://127.0.0.1:{grpc_port}/proxy"


def web_command(
    path: Path | None, web_port: int = WEB_PORT, grpc_port: int = GRPC_PORT
) -> list[str]:
    """rerun's web viewer serving ``path`` (or waiting for a live stream if None),
    bound to 127.0.0.1 only (never 0.0.0.0)."""
    return [
        sys.executable,
        "-m",
        "rerun",
        "--web-viewer",
        "--bind",
        "127.0.0.1",
        "--web-viewer-port",
        str(web_port),
        "--port",
        str(grpc_port),
        *([] if path is None else [str(path)]),
    ]


def _rerun_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rerun-sdk")
    except PackageNotFoundError:
        return "0.41.0"


def view(path: Path, env: Mapping[str, str] | None = None, web: bool = False) -> int:
    """Open ``path`` in the rerun viewer where there is a display; else print how to.

    With ``web``, serve rerun's web viewer on 127.0.0.1 instead (until Ctrl-C),
    for a browser on this machine or through an SSH tunnel.

    Returns:
        The exit status (0).

    Raises:
        RecordingError: If there is no such file, or it is not a rerun recording.
    """
    env = os.environ if env is None else env
    if path.exists() and not path.is_file():
        raise RecordingError(f"{path} is not a regular file, so not a recording.")
    if not path.is_file():
        raise RecordingError(f"No recording at {path}.")
    from rerun.chunk import RrdReader

    try:
        RrdReader(path).recordings()
    except Exception as exc:  # rerun raises its own (Rust) error types
        raise RecordingError(f"{path} is not a rerun recording ({exc}).") from None
    if web:
        print(
            f"Serving {path} on 127.0.0.1 only; open {web_url()}\n"
            f"(from another machine: ssh -L {WEB_PORT}:127.0.0.1:{WEB_PORT} "
            f"-L {GRPC_PORT}:127.0.0.1:{GRPC_PORT} THIS-HOST, then the same address). "
            "Ctrl-C stops it.",
            flush=True,
        )
        with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C is how it ends
            subprocess.run(web_command(path), check=False)
        return 0
    if has_display(env):
        subprocess.run([sys.executable, "-m", "rerun", str(path)], check=False)
        return 0
    where = path.resolve()
    print(
        f"No display here (DISPLAY and WAYLAND_DISPLAY are unset). To look at {path}:\n"
        f"  - in a browser: sumoshield view --web {where}\n"
        f"    (serves rerun's web viewer on 127.0.0.1:{WEB_PORT} only; from another machine\n"
        f"    ssh -L {WEB_PORT}:127.0.0.1:{WEB_PORT} -L {GRPC_PORT}:127.0.0.1:{GRPC_PORT} "
        "THIS-HOST first)\n"
        f"  - on a machine with a display: sumoshield view {where}\n"
        f"    (or anywhere: pip install rerun-sdk=={_rerun_version()}, then rerun {where})\n"
        "  (in a sumoshield checkout, put `uv run` before sumoshield)"
    )
    return 0
