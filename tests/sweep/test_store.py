"""The per-run Parquet parts: atomic, schema-stable, failed runs retried."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from sumoshield.sweep.store import SCHEMA, ResultStore
from sumoshield.sweep.task import POINT_FIELDS, RESULT_FIELDS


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


def _finished(tmp_path: Path) -> tuple[dict[str, Any], Any, Any]:
    """A finished run's row through the real ``result_row``, every field set (none
    null), and the result it came from."""
    import dataclasses

    from sumoshield.games.solve import InfoModel
    from sumoshield.runtime.loop import RunConfig, RunResult
    from sumoshield.sim.scenario import load_scenario
    from sumoshield.sim.session import OthersMode
    from sumoshield.sweep.config import GridPoint
    from sumoshield.sweep.task import RunTask, result_row

    values = {int: 3, float: 2.5, bool: True, str: "x"}
    fields = {}
    for f in dataclasses.fields(RunResult):
        kind = next(t for t in (bool, int, float, str) if t.__name__ in str(f.type))
        fields[f.name] = values[kind]
    fields["collision_records"] = ((1.5, "ego", "car.0", "collision"),)
    result = RunResult(**fields)
    point = GridPoint("crosswalk", 2, 450.0, 7, True, InfoModel.EGO_EXACT, OthersMode.SUMO)
    task = RunTask(point, RunConfig(load_scenario("crosswalk")), tmp_path)
    return result_row(task, result), result, point


def test_every_field_of_a_run_is_a_column(tmp_path: Path) -> None:
    """The schema is made from the grid point and the run's result: a field added to
    either is kept, not dropped (a name missing from a hand-kept list was, silently)."""
    row, result, point = _finished(tmp_path)
    store = ResultStore(tmp_path)
    store.open()
    store.append(row)
    got = store.read().to_pylist()[0]
    assert set(row) == set(SCHEMA.names)
    fields = result.as_json()
    for name in RESULT_FIELDS:
        value = fields[name]
        assert got[name] == (json.dumps(value) if name == "collision_records" else value), name
    assert got["agent"] == "x" and got["decision_period_s"] == 0.5
    assert {k: got[k] for k in POINT_FIELDS} == point.coordinates()
