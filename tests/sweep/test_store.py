"""The per-run Parquet parts: atomic, schema-stable, failed runs retried."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from sumoshield.errors import ConfigError
from sumoshield.sweep.store import SCHEMA, ResultStore


def _row(key: str, status: str = "ok", **extra: Any) -> dict[str, Any]:
    row: dict[str, Any] = {"key": key, "status": status, "scenario": "crosswalk", "delay": 1}
    row.update(extra)
    return row


def test_append_read_and_done_keys(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    store.open()
    assert store.read().num_rows == 0
    store.append(_row("a", collisions=2, ego_travel_time_s=None))
    store.append(_row("b", status="failed", error="SimulationError: boom"))
    table = store.read()
    assert table.schema == SCHEMA
    assert table["key"].to_pylist() == ["a", "b"]
    assert table["collisions"].to_pylist() == [2, None]
    assert store.done_keys() == {"a"}  # a failed run is not done: a rerun tries it again
    assert store.read(["b", "zzz"])["key"].to_pylist() == ["b"]


def test_rerun_of_failed_replaces_its_part(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    store.open()
    store.append(_row("a", status="failed", error="x"))
    store.append(_row("a", steps=10))
    table = store.read()
    assert table.num_rows == 1
    assert table["status"].to_pylist() == ["ok"]


def test_open_removes_partial_writes(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    store.open()
    store.append(_row("a"))
    leftover = store.runs_dir / ".b.1234.tmp"
    leftover.write_bytes(b"PAR1 half a file")
    assert store.read().num_rows == 1  # hidden temp files are never read
    store.open()
    assert not leftover.exists()


def test_unreadable_part_is_one_line(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    store.open()
    bad = store.runs_dir / "x.parquet"
    bad.write_bytes(b"not parquet at all")
    with pytest.raises(
        ConfigError, match=re.escape(f"Sweep result part {bad} must be a Parquet file")
    ):
        store.done_keys()
