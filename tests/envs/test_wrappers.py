"""ActionMasks: the shield's mask on the outside of gymnasium.make's wrappers."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sumoshield.envs
from sumoshield.envs import ActionMasks


def test_the_mask_is_reachable_on_the_outermost_wrapper() -> None:
    plain = gym.make("sumoshield/Crosswalk-v0", duration_s=50)
    assert not hasattr(plain, "action_masks")  # gymnasium's wrappers do not forward it
    env = ActionMasks(plain)
    try:
        _, info = env.reset(seed=1)
        mask = env.action_masks()
        assert mask.dtype == np.bool_ and mask.shape == (3,)
        assert (mask == info["action_mask"]).all() or not info["action_mask"].any()
        assert isinstance(sumoshield.envs.make("sumoshield/Crosswalk-v0"), ActionMasks)
    finally:
        env.close()


def test_it_wraps_only_sumoshield_environments() -> None:
    env = ActionMasks(gym.make("CartPole-v1"))
    with pytest.raises(TypeError, match="ActionMasks wraps a sumoshield environment"):
        env.action_masks()
