"""Gymnasium environments of sumoshield's scenarios, shielded (the ``gym`` extra).

Importing this package registers (:func:`register_envs`, once per process):

* ``sumoshield/Intersection-v0``: the bundled ``intersection`` scenario;
* ``sumoshield/Crosswalk-v0``: the bundled ``crosswalk`` scenario;
* ``sumoshield/Scenario-v0``: any scenario, ``gymnasium.make("sumoshield/Scenario-v0",
  scenario="path/to/mine.toml")`` (a path or a bundled name).

Every keyword of :class:`~sumoshield.envs.env.SumoShieldEnv` passes through
``gymnasium.make`` (``action_type="continuous"``, ``shield="off"``, ``delay=0``,
``duration_s=60``, ...). The observation, actions, reward, shield modes and episode
ends are documented in :mod:`sumoshield.envs.env`. Registration is the one thing
that happens at import here (the Gymnasium convention); ``import sumoshield``
does not import this package.

A shielded episode at delay 0 with random allowed actions (mostly accelerating)
never collides:

>>> import numpy as np, sumoshield.envs
>>> env = sumoshield.envs.make("sumoshield/Intersection-v0", delay=0, duration_s=60)
>>> obs, info = env.reset(seed=6)
>>> rng, done, hit = np.random.default_rng(6), False, False
>>> while not done:
...     mask = env.action_masks()
...     action = 2 if mask[2] and rng.random() < 0.7 else int(rng.choice(np.flatnonzero(mask)))
...     obs, reward, terminated, truncated, info = env.step(action)
...     hit, done = hit or info["collision"], terminated or truncated
>>> hit, info["arrived"] or truncated
(False, True)
>>> env.close()

libsumo runs one simulation per process: vectorise with subprocesses,
:func:`make_vector` (``gymnasium.vector.AsyncVectorEnv`` with the ``spawn`` context).
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym

from sumoshield.envs.env import SumoShieldEnv
from sumoshield.envs.wrappers import ActionMasks

__all__ = ["ENV_IDS", "ActionMasks", "SumoShieldEnv", "make", "make_vector", "register_envs"]

ENTRY_POINT = "sumoshield.envs.env:SumoShieldEnv"

ENV_IDS: dict[str, dict[str, Any]] = {
    "sumoshield/Intersection-v0": {"scenario": "intersection"},
    "sumoshield/Crosswalk-v0": {"scenario": "crosswalk"},
    "sumoshield/Scenario-v0": {},
}
"""The registered ids and their default keywords."""


def register_envs() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (again: nothing happens)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=ENTRY_POINT, kwargs=dict(kwargs))


def make(env_id: str, **kwargs: Any) -> ActionMasks:
    """``gymnasium.make(env_id, **kwargs)`` with ``action_masks()`` on the outside."""
    return ActionMasks(gym.make(env_id, **kwargs))


def make_vector(env_id: str, num_envs: int, **kwargs: Any) -> gym.vector.AsyncVectorEnv:
    """``num_envs`` environments in subprocesses (``spawn``: libsumo is one simulation
    per process, and a forked child would share its parent's)."""
    fns = [functools.partial(make, env_id, **kwargs) for _ in range(num_envs)]
    return gym.vector.AsyncVectorEnv(fns, context="spawn")


register_envs()
