"""A buffer of steps as the columns every per-step drawing reads.

The sink sends what it buffered in one ``send_columns`` call per entity; this
module turns the buffered :class:`~sumoshield.runtime.loop.StepRecord` list into
numpy columns once (:class:`Batch`), so that the entities, the series and the
decisions are drawn from the same arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa  # type: ignore[import-untyped]
import rerun as rr

from sumoshield.record import paths as P
from sumoshield.record.scene import Scene, oriented_boxes
from sumoshield.sim.scenario import RoadUserKind

if TYPE_CHECKING:
    from sumoshield.runtime.loop import StepRecord


def strips(points: np.ndarray) -> Any:
    """Equal-length polylines ``(n, k, 2)`` as rerun's LineStrip2D arrow array.

    Built directly: rerun's own conversion walks the strips one by one in Python.
    """
    n, k = points.shape[0], points.shape[1] if points.ndim == 3 else 0
    dtype = rr.components.LineStrip2DBatch._ARROW_DATATYPE
    assert dtype is not None
    flat = pa.array(np.ascontiguousarray(points, dtype=np.float32).reshape(-1))
    inner = pa.FixedSizeListArray.from_arrays(flat, type=dtype.value_type)
    offsets = pa.array(np.arange(0, n * k + 1, max(k, 1), dtype=np.int32)[: n + 1])
    return pa.ListArray.from_arrays(offsets, inner, type=dtype)


@dataclass(frozen=True, slots=True)
class Bodies:
    """Road users of consecutive steps: ``values`` columns x, y, heading, length,
    width, is-vehicle (one row per user), ``counts`` users per step."""

    values: np.ndarray
    counts: np.ndarray


def bodies_of(scene: Scene, per_step: list[tuple[Any, ...]]) -> Bodies:
    """Many road users over many steps as one array (one Python pass over them)."""
    widths = scene.widths_m
    vehicle = RoadUserKind.VEHICLE
    counts = np.fromiter((len(users) for users in per_step), np.int64, len(per_step))
    rows = [
        (
            u.x_m,
            u.y_m,
            u.angle_deg,
            u.length_m,
            widths.get(u.stream_id, u.length_m),
            u.kind is vehicle,
        )
        for users in per_step
        for u in users
    ]
    values = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return Bodies(values, counts)


def boxes_columns(bodies: Bodies) -> rr.ComponentColumnList:
    """Oriented-box strips of many road users over many steps, partitioned per step."""
    v = bodies.values
    if not len(v):
        empty = np.zeros((0, 5, 2), dtype=np.float32)
        return rr.LineStrips2D.columns(strips=strips(empty)).partition(bodies.counts)
    boxes = oriented_boxes(v[:, 0], v[:, 1], v[:, 2], v[:, 3], v[:, 4], v[:, 5])
    return rr.LineStrips2D.columns(strips=strips(boxes)).partition(bodies.counts)


def nearest(others: Bodies, ex: np.ndarray, ey: np.ndarray) -> np.ndarray:
    """Per step, the distance from the ego to the nearest other road user (NaN: none)."""
    counts = others.counts
    out = np.full(len(counts), np.nan)
    if not len(others.values):
        return out
    ox, oy = others.values[:, 0], others.values[:, 1]
    d = np.hypot(ox - np.repeat(ex, counts), oy - np.repeat(ey, counts))
    seen = counts > 0
    # Empty steps have no elements, so each start's segment is that step's users.
    starts = (np.cumsum(counts) - counts)[seen]
    out[seen] = np.minimum.reduceat(d, starts)
    return out


@dataclass(frozen=True, slots=True)
class Batch:
    """Buffered steps as columns, one entry per step.

    Attributes:
        records: The steps themselves.
        step: Their decision step numbers.
        time_s: Their simulation times.
        ego_x_m: The ego's x (SUMO coordinates).
        ego_y_m: The ego's y.
        speed_mps: The ego's speed.
        next_zone_m: The ego's distance to its next conflict zone (NaN: none left).
        applied: The applied action (negative: emergency brake).
        intervened: Whether the shield overrode the agent.
        others: The other road users' true bodies.
    """

    records: list[StepRecord]
    step: np.ndarray
    time_s: np.ndarray
    ego_x_m: np.ndarray
    ego_y_m: np.ndarray
    speed_mps: np.ndarray
    next_zone_m: np.ndarray
    applied: np.ndarray
    intervened: np.ndarray
    others: Bodies

    @classmethod
    def of(cls, records: list[StepRecord], scene: Scene) -> Batch:
        """The columns of ``records`` (not empty), drawn on ``scene``."""
        egos = [s.snapshot.ego for s in records]
        return cls(
            records=records,
            step=np.array([s.step for s in records], dtype=np.int64),
            time_s=np.array([s.time_s for s in records], dtype=np.float64),
            ego_x_m=np.array([e.x_m for e in egos]),
            ego_y_m=np.array([e.y_m for e in egos]),
            speed_mps=np.array([e.speed_mps for e in egos]),
            next_zone_m=scene.next_zone_m(np.array([e.dist_to_zone_m for e in egos])),
            applied=np.array([s.applied for s in records], dtype=np.int64),
            intervened=np.array([s.verdict is not None and s.verdict.intervened for s in records]),
            others=bodies_of(scene, [s.snapshot.others for s in records]),
        )

    def __len__(self) -> int:
        return len(self.records)

    def index(self, keep: np.ndarray | None = None) -> list[rr.TimeColumn]:
        """The two timelines of every step (or of the steps ``keep`` selects)."""
        step, time_s = (self.step, self.time_s)
        if keep is not None:
            step, time_s = step[keep], time_s[keep]
        return [rr.TimeColumn(P.STEP, sequence=step), rr.TimeColumn(P.SIM_TIME, duration=time_s)]
