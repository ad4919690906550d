"""The sweep's results: a Parquet dataset with one part file per finished run.

Each finished run is written at once to ``DIR/runs/<key>.parquet`` through a
temporary file and an atomic rename, so a sweep killed at any moment leaves only
whole rows behind, and a rerun knows what is done from the file names and
statuses. A failed run that is rerun replaces its own part.

A part that cannot be read (a truncated copy, a stray file) is moved to
``DIR/unreadable/`` and reported, never making the other rows unreadable; its
grid point counts as not done, so the sweep runs it again.
"""

from __future__ import annotations

import enum
import os
import types
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Final

import pyarrow as pa  # type: ignore[import-untyped]

from sumoshield.inputs import make_dir, write_atomically
from sumoshield.runtime.loop import RunResult
from sumoshield.sweep.config import GridPoint
from sumoshield.sweep.task import POINT_FIELDS, RESULT_FIELDS, STATUS_OK


def _arrow_type(hint: Any) -> pa.DataType:
    """The column type of a field's type hint: its type without ``None`` (null
    stands for it), enums and tuples as strings (an enum's value, JSON)."""
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        hint = args[0]
    if hint is bool:
        return pa.bool_()
    if hint is int:
        return pa.int64()
    if hint is float:
        return pa.float64()
    if hint is str or (isinstance(hint, type) and issubclass(hint, enum.Enum)):
        return pa.string()
    if typing.get_origin(hint) is tuple:
        return pa.string()
    raise TypeError(f"no column type for {hint!r}")  # a new kind of field: map it here


def _schema() -> pa.Schema:
    """Sweep columns, the point's coordinates, the run's fields: from the dataclasses."""
    point, result = typing.get_type_hints(GridPoint), typing.get_type_hints(RunResult)
    # the columns of base_row that are neither
    columns: list[tuple[str, Any]] = [("key", str), ("status", str), ("error", str)]
    columns += [(name, point[name]) for name in POINT_FIELDS]
    columns += [("decision_period_s", float)]
    columns += [(name, result[name]) for name in RESULT_FIELDS]
    columns += [("recording", str)]
    return pa.schema([(name, _arrow_type(hint)) for name, hint in columns])


SCHEMA: Final[pa.Schema] = _schema()
"""Every part has exactly this schema (a failed run's result columns are null): made
from :class:`~sumoshield.sweep.config.GridPoint` and
:class:`~sumoshield.runtime.loop.RunResult`, so no field of theirs is dropped.

Parts written before a column existed read back with that column null."""


class ResultStore:
    """The Parquet dataset of one sweep output folder.

    Args:
        out_dir: The sweep's output folder (``DIR``); parts go to ``DIR/runs/``.
    """

    def __init__(self, out_dir: Path) -> None:
        self.out_dir = Path(out_dir)
        self.runs_dir = self.out_dir / "runs"
        self.unreadable_dir = self.out_dir / "unreadable"
        self.set_aside: list[tuple[Path, str]] = []
        """Parts moved to :attr:`unreadable_dir` by :meth:`read`, with the reason."""
        self._reported = 0

    def open(self) -> None:
        """Create the folders and remove temporary files a killed sweep left."""
        make_dir(self.runs_dir, "sweep results folder")
        for tmp in self.runs_dir.glob(".*.tmp"):
            tmp.unlink(missing_ok=True)

    def append(self, row: dict[str, Any]) -> Path:
        """Write one run's row as its own part, atomically; returns the part's path."""
        import pyarrow.parquet as pq  # type: ignore[import-untyped]

        final = self.runs_dir / f"{row['key']}.parquet"
        table = pa.Table.from_pylist([{name: row.get(name) for name in SCHEMA.names}], SCHEMA)
        return write_atomically(final, lambda tmp: pq.write_table(table, tmp))

    def read(self, keys: Iterable[str] | None = None) -> pa.Table:
        """All rows (or those of ``keys``), as one table with :data:`SCHEMA`."""
        import pyarrow.dataset as ds  # type: ignore[import-untyped]

        if not self.runs_dir.is_dir() or not any(self.runs_dir.glob("*.parquet")):
            return SCHEMA.empty_table()
        try:
            table = ds.dataset(self.runs_dir, format="parquet", schema=SCHEMA).to_table()
        except (pa.ArrowException, OSError):
            table = self._read_part_by_part()
        if keys is not None:
            import pyarrow.compute as pc  # type: ignore[import-untyped]

            table = table.filter(pc.is_in(table["key"], pa.array(sorted(set(keys)), pa.string())))
        return table.sort_by("key")

    def _read_part_by_part(self) -> pa.Table:
        """The slow path, once some part failed: read each part alone, set aside the bad."""
        import pyarrow.parquet as pq

        tables = []
        for part in sorted(self.runs_dir.glob("*.parquet")):
            try:
                got = pq.read_table(part)
                columns = [
                    got[f.name].cast(f.type)
                    if f.name in got.column_names
                    else pa.nulls(got.num_rows, f.type)
                    for f in SCHEMA
                ]
                tables.append(pa.Table.from_arrays(columns, schema=SCHEMA))
            except (pa.ArrowException, OSError) as exc:
                self._set_aside(part, f"{type(exc).__name__}: {exc}")
        return pa.concat_tables(tables) if tables else SCHEMA.empty_table()

    def newly_set_aside(self) -> list[tuple[Path, str]]:
        """The parts set aside since the last call (to report each once)."""
        new = self.set_aside[self._reported :]
        self._reported = len(self.set_aside)
        return new

    def _set_aside(self, part: Path, reason: str) -> None:
        self.unreadable_dir.mkdir(parents=True, exist_ok=True)
        target = self.unreadable_dir / part.name
        os.replace(part, target)
        self.set_aside.append((target, reason))

    def done_keys(self) -> set[str]:
        """Keys of the runs that finished (status ok); failed runs are tried again."""
        table = self.read()
        return {
            k
            for k, s in zip(table["key"].to_pylist(), table["status"].to_pylist(), strict=True)
            if s == STATUS_OK
        }
