"""``sumoshield view`` and ``run --record`` through the real command line."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sumoshield.cli import main
from sumoshield.record import RecordingError, view


def test_missing_recording_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "none.rrd"
    assert main(["view", str(missing)]) == 2
    err = capsys.readouterr().err
    assert err == f"sumoshield: error: No recording at {missing}.\n"


def test_not_a_recording_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "bad.rrd"
    bad.write_text("hello")
    with pytest.raises(RecordingError, match=re.escape(f"{bad} is not a rerun recording")):
        view(bad, env={})


def test_record_then_view_without_display(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["run", "crosswalk", "--seed", "3", "--record", "--json"]) == 0
    written = Path("runs/crosswalk-delay2-seed3.rrd")
    assert written.is_file()
    capsys.readouterr()
    assert main(["view", str(written)]) == 0
    out = capsys.readouterr().out
    where = written.resolve()
    # Commands that work where sumoshield is installed (a wheel: no checkout, no uv),
    # with a note for a checkout; serving on loopback only.
    assert f"  - in a browser: sumoshield view --web {where}\n" in out
    assert f"  - on a machine with a display: sumoshield view {where}\n" in out
    assert "from the sumoshield checkout" not in out and "from the checkout" not in out
    assert "in a sumoshield checkout, put `uv run` before sumoshield" in out
    assert "0.0.0.0" not in out and "127.0.0.1:9090" in out


def test_web_viewer_binds_loopback_only() -> None:
    from sumoshield.record.view import web_command, web_url

    cmd = web_command(Path("x.rrd"))
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1"
    assert web_url().startswith("http://127.0.0.1:9090/?url=rerun%2Bhttp://127.0.0.1:9876")
