"""``tools/screenshot_recording.py``'s reading of the viewer's state, on a state
built like rerun 0.41's web viewer's (its layout read off a dump)."""

from __future__ import annotations

import runpy

from tests.conftest import REPO

TOOL = runpy.run_path(str(REPO / "tools" / "screenshot_recording.py"), run_name="tool")


def _varint(n: int) -> bytes:
    out = b""
    while True:
        b, n = n & 0x7F, n >> 7
        if not n:
            return out + bytes([b])
        out += bytes([b | 0x80])


def _len(number: int, payload: bytes) -> bytes:
    return _varint(number << 3 | 2) + _varint(len(payload)) + payload


def _int(number: int, value: int) -> bytes:
    return _varint(number << 3) + _varint(value)


def _timeline(name: str, kind: int, span: bytes) -> bytes:
    return _len(1, _len(1, name.encode())) + _int(2, kind) + _len(3, span)


def _state(cursor_s: float, cursor_first: bool = False) -> bytes:
    ranges = _len(2, _timeline("sim_time", 2, _int(1, 10_100_000_000) + _int(2, 66_599_999_999)))
    ranges += _len(2, _timeline("step", 1, _int(2, 113)))
    cursor = _len(3, _timeline("sim_time", 2, _int(1, round(cursor_s * 1e9))))
    body = cursor + ranges if cursor_first else ranges + cursor
    recording = _len(1, b"Recording:sumoshield:abc") + body
    return _len(1, b"about:recording?app_id=sumoshield") + _len(3, recording)


def test_reads_the_timeline_end_and_the_cursor() -> None:
    state = _state(26.1)
    assert TOOL["timeline_end"](state, "sim_time") == 66_599_999_999
    assert TOOL["timeline_end"](state, "step") == 113
    assert TOOL["time_cursor"](state, "sim_time") == 26_100_000_000
    assert TOOL["time_cursor"](state, "step") is None  # the cursor is on sim_time
    # In whichever order the two come, the range is not taken for the cursor.
    assert TOOL["time_cursor"](_state(30.0, cursor_first=True), "sim_time") == 30_000_000_000
    assert TOOL["time_cursor"](_state(30.0, cursor_first=False), "sim_time") == 30_000_000_000
    assert TOOL["timeline_end"](b"", "sim_time") is None
    assert TOOL["timeline_end"](b"\xff\xff garbage", "sim_time") is None
