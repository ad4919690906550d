"""The per-run Parquet parts: atomic, schema-stable, failed runs retried."""

from __future__ import annotations

from pathlib import Path
from typing import Any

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


def test_unreadable_part_is_set_aside_not_fatal(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    store.open()
    store.append(_row("a"))
    store.append(_row("b"))
    (store.runs_dir / "junk.parquet").write_bytes(b"12345")
    table = store.read()
    assert table["key"].to_pylist() == ["a", "b"]
    assert table.schema == SCHEMA
    [(moved, reason)] = store.newly_set_aside()
    assert moved == tmp_path / "unreadable" / "junk.parquet" and moved.is_file()
    assert "Parquet" in reason
    assert not (store.runs_dir / "junk.parquet").exists()
    assert store.newly_set_aside() == []  # reported once
    assert store.done_keys() == {"a", "b"}


def test_parts_without_newer_columns_read_as_null(tmp_path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    store = ResultStore(tmp_path)
    store.open()
    old = pa.table({"key": ["old"], "status": ["ok"], "delay": [1]})
    pq.write_table(old, store.runs_dir / "old.parquet")
    store.append(_row("new", arrived=True))
    table = store.read()
    assert table["key"].to_pylist() == ["new", "old"]
    assert table["arrived"].to_pylist() == [True, None]
