"""Wrappers for the shielded environments.

Gymnasium's wrappers do not forward methods (since 1.0), so the environment's
:meth:`~sumoshield.envs.env.SumoShieldEnv.action_masks` is not reachable on what
``gymnasium.make`` returns; :class:`ActionMasks` puts it back on the outside, where
sb3-contrib's MaskablePPO (and any masked policy) calls it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sumoshield.envs.env import SumoShieldEnv


class ActionMasks(gym.Wrapper[np.ndarray, Any, np.ndarray, Any]):
    """Exposes the shield's allowed actions as ``action_masks()`` on the outermost env."""

    def action_masks(self) -> np.ndarray:
        """The shield's allowed actions for the next step (a bool array over D, S, A)."""
        env = self.env.unwrapped
        if not isinstance(env, SumoShieldEnv):
            raise TypeError(f"ActionMasks wraps a sumoshield environment, not {env!r}")
        return env.action_masks()
