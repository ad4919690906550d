"""Vectorised environments: one SUMO per subprocess (libsumo is one simulation per process)."""

from __future__ import annotations

import numpy as np

import sumoshield.envs


def test_two_environments_step_in_spawned_subprocesses() -> None:
    envs = sumoshield.envs.make_vector("sumoshield/Intersection-v0", 2, delay=0, duration_s=30)
    try:
        obs, infos = envs.reset(seed=[3, 4])
        assert obs.shape == (2, *envs.single_observation_space.shape)  # type: ignore[misc]
        assert list(infos["seed"]) == [3, 4]
        assert infos["action_mask"].shape == (2, 3)
        first = obs.copy()
        for _ in range(5):
            obs, rewards, _, _, infos = envs.step(np.array([2, 0]))
            assert rewards.shape == (2,) and not infos["collision"].any()
        # Two simulations, each its own: seeds differ, and so do the road users seen.
        assert not np.array_equal(first[0], first[1])
        assert not np.array_equal(obs[0], obs[1])  # one accelerated, one braked
        masks = envs.call("action_masks")
        assert len(masks) == 2 and all(m.dtype == np.bool_ and m.any() for m in masks)
    finally:
        envs.close()
