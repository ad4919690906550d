"""Rerun recordings of runs: what the shield believed, what was really there.

:class:`RerunSink` is the runtime loop's record stage; :func:`recording_path`
names the file ``--record`` writes; :func:`view` opens one. The layout (entity
paths, timelines) is in :mod:`sumoshield.record.paths`.
"""

from __future__ import annotations

from sumoshield.record.sink import RerunSink, blueprint, recording_path
from sumoshield.record.view import RecordingError, view

__all__ = ["RecordingError", "RerunSink", "blueprint", "recording_path", "view"]
