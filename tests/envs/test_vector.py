"""Vectorised environments: one SUMO per subprocess (libsumo is one simulation per process)."""

from __future__ import annotations

import numpy as np

import sumoshield.envs


def test_two_environments_step_in_spawned_subprocesses() -> None:
    # 12 s: the ego departs at 10 s, so each episode is truncated after 4 steps.
    envs = sumoshield.envs.make_vector("sumoshield/Intersection-v0", 2, delay=0, duration_s=12)
    try:
        obs, infos = envs.reset(seed=[3, 4])
        assert obs.shape == (2, *envs.single_observation_space.shape)  # type: ignore[misc]
        assert list(infos["seed"]) == [3, 4]
        assert infos["action_mask"].shape == (2, 3)
        first = obs.copy()
        ends = 0
        for i in range(8):  # through an episode's end and the autoreset after it
            obs, rewards, _, truncated, infos = envs.step(np.array([2, 0]))
            assert rewards.shape == (2,) and not infos["collision"].any()
            ends += truncated.all()
            if i == 2:  # two simulations, each its own: one accelerated, one braked
                assert obs[0][1] > obs[1][1]
        assert ends == 1
        assert not np.array_equal(first[0], first[1])  # the seeds differ
        masks = envs.call("action_masks")
        assert len(masks) == 2 and all(m.dtype == np.bool_ and m.any() for m in masks)
    finally:
        envs.close()
