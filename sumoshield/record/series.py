"""The time series: the ego's speed, acceleration and distances, the shield's actions and verdicts.

:func:`send_styles` names and colours every series once (the plot legends show
the names); :func:`send_series` sends a :class:`~sumoshield.record.columns.Batch`
as one column per series.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
import rerun as rr

from sumoshield.games.longitudinal import TRAFFIC_LABELS
from sumoshield.record import paths as P
from sumoshield.record.columns import Batch, nearest
from sumoshield.record.style import BLUE, GREEN, ORANGE, RED

SERIES: Final = {
    P.SPEED_EGO: ("ego speed", GREEN),
    P.ACCEL_EGO: ("ego acceleration", GREEN),
    P.DIST_EGO_ZONE: ("ego to next zone", GREEN),
    P.DIST_NEAREST: ("ego to nearest road user", BLUE),
    P.DECIDE_US: ("shield decision time", BLUE),
}
"""Name and colour of each single time series (the plot legends show the names)."""

MULTI_SERIES: Final = {
    # A wide line under a thin one: where the two are equal both stay visible.
    P.SHIELD_ACTIONS: (["proposed by the agent", "applied"], [BLUE, ORANGE], [6.0, 2.0]),
    P.SHIELD_VERDICT: (
        ["allowed actions (count)", "intervened (1 = yes)"],
        [GREEN, RED],
        [6.0, 2.0],
    ),
    P.PLOT_SCORES: (
        [f"score {label}" for label in TRAFFIC_LABELS],
        [RED, BLUE, GREEN][: len(TRAFFIC_LABELS)],
        [2.0] * len(TRAFFIC_LABELS),
    ),
}
"""Names, colours and widths of the series of each multi-series plot, in column order."""


def send_styles(rec: rr.RecordingStream) -> None:
    """Name, colour (and width) of every series, static."""
    for path, (name, color) in SERIES.items():
        rec.log(path, rr.SeriesLines(names=name, colors=color), static=True)
    for path, (names, cols, widths) in MULTI_SERIES.items():
        rec.log(path, rr.SeriesLines(names=names, colors=cols, widths=widths), static=True)


def send_series(rec: rr.RecordingStream, batch: Batch) -> None:
    """Every time series, for every step of ``batch``."""
    buf = batch.records
    scalars(rec, P.SPEED_EGO, batch, batch.speed_mps)
    scalars(rec, P.ACCEL_EGO, batch, np.array([s.acceleration_mps2 for s in buf]))
    scalars(rec, P.DIST_EGO_ZONE, batch, batch.next_zone_m)
    scalars(rec, P.DIST_NEAREST, batch, nearest(batch.others, batch.ego_x_m, batch.ego_y_m))
    proposed = np.array([s.proposed for s in buf], dtype=np.float64)
    scalars(rec, P.SHIELD_ACTIONS, batch, np.column_stack([proposed, batch.applied]))
    shielded = np.array([s.verdict is not None for s in buf])
    allowed = np.array([0 if s.verdict is None else s.verdict.allowed.bit_count() for s in buf])
    verdict = np.column_stack([allowed, batch.intervened]).astype(np.float64)
    scalars(rec, P.SHIELD_VERDICT, batch, np.where(shielded[:, None], verdict, np.nan))
    scalars(
        rec,
        P.DECIDE_US,
        batch,
        np.array([np.nan if s.verdict is None else s.verdict.decide_ns / 1e3 for s in buf]),
    )
    nan_scores = [math.nan] * len(TRAFFIC_LABELS)
    scores = np.array(
        [
            s.verdict.scores
            if s.verdict is not None and s.verdict.scores is not None
            else nan_scores
            for s in buf
        ],
        dtype=np.float64,
    )
    scalars(rec, P.PLOT_SCORES, batch, np.where(np.isinf(scores), np.nan, scores))


def scalars(rec: rr.RecordingStream, path: str, batch: Batch, values: np.ndarray) -> None:
    """A time series column (one or several series); steps with a NaN are left out."""
    keep = ~np.isnan(values) if values.ndim == 1 else ~np.isnan(values).any(axis=1)
    if not keep.any():
        return
    index = batch.index() if keep.all() else batch.index(keep)
    rec.send_columns(path, indexes=index, columns=rr.Scalars.columns(scalars=values[keep]))
