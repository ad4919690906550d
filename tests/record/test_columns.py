"""A buffer of steps as columns: the nearest road user per step, the timelines."""

from __future__ import annotations

import math

import numpy as np

from sumoshield.record import paths as P
from sumoshield.record.columns import Bodies, nearest


def test_nearest_is_per_step_and_nan_without_anyone() -> None:
    # Step 0: users at 5 m and 13 m; step 1: nobody; step 2: one at 1 m.
    values = np.array(
        [[3.0, 4.0, 0, 5, 2, 1], [5.0, 12.0, 0, 5, 2, 1], [1.0, 0.0, 0, 5, 2, 1]],
        dtype=np.float64,
    )
    others = Bodies(values, np.array([2, 0, 1]))
    got = nearest(others, np.zeros(3), np.zeros(3))
    assert got[0] == 5.0 and math.isnan(got[1]) and got[2] == 1.0
    empty = nearest(Bodies(np.zeros((0, 6)), np.array([0, 0])), np.zeros(2), np.zeros(2))
    assert np.isnan(empty).all()


def test_a_batch_index_keeps_only_the_selected_steps() -> None:
    from sumoshield.record.columns import Batch

    zeros = np.zeros(3)
    batch = Batch(
        records=[],
        step=np.array([3, 4, 5]),
        time_s=np.array([1.5, 2.0, 2.5]),
        ego_x_m=zeros,
        ego_y_m=zeros,
        speed_mps=zeros,
        next_zone_m=zeros,
        applied=zeros,
        intervened=zeros,
        others=Bodies(np.zeros((0, 6)), np.zeros(3, dtype=np.int64)),
    )
    steps, times = batch.index(np.array([True, False, True]))
    assert steps.timeline_name() == P.STEP and times.timeline_name() == P.SIM_TIME
    assert steps.as_arrow_array().to_pylist() == [3, 5]
    assert len(times.as_arrow_array()) == 2
