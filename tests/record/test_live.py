"""``run --connect`` / ``--spawn`` refuse a missing viewer at once, in one line."""

from __future__ import annotations

import re
import socket
from collections.abc import Iterator

import pytest

from sumoshield.cli import main
from sumoshield.record import RecordingError
from sumoshield.record.live import check_spawn, check_viewer, spawn_viewer, viewer_address


@pytest.fixture
def free_port() -> int:
    """A port nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
    return port


@pytest.fixture
def listener() -> Iterator[int]:
    """A port something listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


def test_connect_without_a_viewer_is_one_line_and_exit_2(
    free_port: int, capsys: pytest.CaptureFixture[str]
) -> None:
    url = f"rerun+http://127.0.0.1:{free_port}/proxy"
    assert main(["run", "intersection", "--duration", "12", "--connect", url]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1
    assert err.startswith(f"sumoshield: error: No rerun viewer listening on 127.0.0.1:{free_port} ")
    assert "start one with `rerun`" in err and "drop --connect" in err


def test_spawn_without_a_display_is_one_line_and_exit_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["run", "intersection", "--duration", "12", "--spawn"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--spawn opens a native rerun viewer, but there is no display here" in err


def test_a_listening_viewer_passes(listener: int) -> None:
    check_viewer(f"rerun+http://127.0.0.1:{listener}/proxy")


def test_spawn_with_a_display_passes_the_check() -> None:
    check_spawn({"DISPLAY": ":0"})
    with pytest.raises(RecordingError, match=re.escape("no display here")):
        check_spawn({"DISPLAY": ""})


@pytest.mark.parametrize(
    ("url", "where"),
    [
        ("rerun+http://127.0.0.1:9876/proxy", ("127.0.0.1", 9876)),
        ("rerun+http://viewer.local/proxy", ("viewer.local", 9876)),
        ("rerun://10.0.0.2:1234", ("10.0.0.2", 1234)),
    ],
)
def test_viewer_address(url: str, where: tuple[str, int]) -> None:
    assert viewer_address(url) == where


@pytest.mark.parametrize(
    "url",
    [
        "http://127.0.0.1:9876/proxy",
        "127.0.0.1:9876",
        "rerun+http://:9876",
        "rerun+http://h:99999/",
    ],
)
def test_a_malformed_address_is_refused(url: str) -> None:
    with pytest.raises(RecordingError, match=re.escape(f"Got {url!r} instead.")):
        viewer_address(url)


def test_a_viewer_that_cannot_open_is_one_line(
    free_port: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A display that does not exist: the viewer starts and exits (no X server).
    monkeypatch.setenv("DISPLAY", ":97")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RecordingError, match=re.escape("The rerun viewer --spawn started exited")):
        spawn_viewer(free_port)


@pytest.mark.slow
def test_a_sink_whose_viewer_never_answers_fails_in_one_line(free_port: int) -> None:
    """Past the CLI's check (a viewer gone between the probe and the run): the sink
    turns rerun's "gRPC has been unable to connect" into a RecordingError (~10 s)."""
    from sumoshield.record import RerunSink
    from sumoshield.runtime.loop import RunConfig, run
    from tests.record.test_sink import short

    sink = RerunSink(None, connect=f"rerun+http://127.0.0.1:{free_port}/proxy")
    with pytest.raises(RecordingError, match=re.escape("stopped taking the recording")):
        run(RunConfig(short("intersection", 12.0)), sink, quiet=True)
