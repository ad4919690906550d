"""``sumoshield view``: open a recording in the rerun viewer, or say how to."""

from __future__ import annotations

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


def view(path: Path, env: Mapping[str, str] | None = None) -> int:
    """Open ``path`` in the rerun viewer where there is a display; else print how to.

    Returns:
        The exit status (0).

    Raises:
        RecordingError: If there is no such file, or it is not a rerun recording.
    """
    env = os.environ if env is None else env
    if not path.is_file():
        raise RecordingError(f"No recording at {path}.")
    from rerun.chunk import RrdReader

    try:
        RrdReader(path).recordings()
    except Exception as exc:  # rerun raises its own (Rust) error types
        raise RecordingError(f"{path} is not a rerun recording ({exc}).") from None
    if has_display(env):
        subprocess.run([sys.executable, "-m", "rerun", str(path)], check=False)
        return 0
    print(
        f"No display here (DISPLAY and WAYLAND_DISPLAY are unset). To look at {path}:\n"
        f"  - on a machine with a display: rerun {path}   (pip install rerun-sdk==0.41.0)\n"
        f"    or, in this project there: uv run sumoshield view {path}\n"
        f"  - in a browser via this machine: rerun --web-viewer {path}"
    )
    return 0
