"""The Gymnasium environment: the API contract, the shield in it, seeding, the loop's decisions."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sumoshield.envs
from sumoshield.envs import ENV_IDS, SumoShieldEnv
from sumoshield.envs.env import EGO_FEATURES, ROAD_USER_FEATURES
from sumoshield.errors import ConfigError
from sumoshield.runtime.agent import ACCELERATE, RecklessAgent
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.scenario import load_scenario
from tests.sinks import Masks


def _bits(mask: np.ndarray) -> int:
    return sum(1 << a for a, ok in enumerate(mask) if ok)


@pytest.mark.parametrize("action_type", ["discrete", "continuous"])
def test_check_env_passes(action_type: str) -> None:
    env = SumoShieldEnv("intersection", action_type=action_type, delay=1, duration_s=25)  # type: ignore[arg-type]
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()


def test_the_ids_are_registered_and_make_their_scenarios() -> None:
    assert set(ENV_IDS) <= set(gym.registry)
    for env_id, name in [
        ("sumoshield/Intersection-v0", "intersection"),
        ("sumoshield/Crosswalk-v0", "crosswalk"),
    ]:
        env = sumoshield.envs.make(env_id, duration_s=45)
        assert env.unwrapped.scenario.name == name  # type: ignore[attr-defined]
        env.close()
    path = load_scenario("crosswalk").source
    env = gym.make("sumoshield/Scenario-v0", scenario=str(path), action_type="continuous")
    assert env.unwrapped.scenario.source == path  # type: ignore[attr-defined]
    assert env.action_space.shape == (1,)
    n = env.unwrapped.n_road_users  # type: ignore[attr-defined]
    assert env.observation_space.shape == (len(EGO_FEATURES) + n * len(ROAD_USER_FEATURES),)
    env.close()
    with pytest.raises(ConfigError, match="'shield' parameter of the environment"):
        SumoShieldEnv("intersection", shield="mask")  # type: ignore[arg-type]


def test_the_mask_is_the_shields_allowed_set_of_the_run() -> None:
    """The reckless agent through the environment decides exactly as ``sumoshield run``:
    the same allowed set at every step, the same travel time."""
    scenario = load_scenario("intersection").with_overrides(delay=2, seed=2)
    masks = Masks()
    result = run(RunConfig(scenario), masks)
    env = SumoShieldEnv(scenario)
    agent = RecklessAgent(scenario.ego.target_speed_mps)
    _, info = env.reset(seed=2)
    seen = [_bits(info["action_mask"])]
    interventions = 0
    done = False
    while not done:
        assert env.perception is not None
        action = agent.propose(env.perception.snapshot.ego)
        _, _, terminated, truncated, info = env.step(action)
        interventions += info["intervened"]
        done = terminated or truncated
        if not done:
            seen.append(_bits(info["action_mask"]))
    env.close()
    assert result.interventions > 0 and 0 < min(masks.allowed) < 7  # the shield acted
    assert seen == masks.allowed
    assert interventions == result.interventions and info["arrived"] == result.arrived


def _random_episodes(shield: str, seeds: tuple[int, ...]) -> list[bool]:
    """Per seed, whether a random policy (mostly accelerating: a uniform random walk
    barely leaves the stop line) collided; shielded, it picks among allowed actions."""
    env = sumoshield.envs.make("sumoshield/Intersection-v0", shield=shield, delay=0, duration_s=70)
    collided = []
    for seed in seeds:
        _, info = env.reset(seed=seed)
        env.action_space.seed(seed)
        rng = np.random.default_rng(seed)
        done = hit = False
        while not done:
            mask = env.action_masks() if shield == "substitute" else np.ones(3, np.bool_)
            if shield == "substitute":
                assert mask.any() and (mask == info["action_mask"]).all()
            action = ACCELERATE if mask[ACCELERATE] and rng.random() < 0.7 else None
            if action is None:
                action = env.action_space.sample(mask=mask.astype(np.int8))
            _, _, terminated, truncated, info = env.step(action)
            assert shield == "off" or not info["intervened"]  # it only picked allowed ones
            hit |= info["collision"]
            done = terminated or truncated
        collided.append(hit)
    env.close()
    return collided


def test_a_shielded_episode_with_random_allowed_actions_never_collides() -> None:
    seeds = (4, 5, 6)
    assert any(_random_episodes("off", seeds))  # the same policy unmasked: seed 4 is hit
    assert not any(_random_episodes("substitute", seeds))


def test_the_substituting_shield_reports_its_interventions() -> None:
    def accelerate_always(shield: str) -> list[dict[str, object]]:
        env = SumoShieldEnv("intersection", shield=shield, delay=2, duration_s=60)  # type: ignore[arg-type]
        _, info = env.reset(seed=10)
        infos = []
        done = False
        while not done:
            before = info["action_mask"]
            _, _, terminated, truncated, info = env.step(ACCELERATE)
            infos.append({**info, "before": before})
            done = terminated or truncated
        env.close()
        return infos

    shielded = accelerate_always("substitute")
    stepped = [i for i in shielded if i["intervened"]]
    assert stepped and all(i["applied"] != ACCELERATE for i in stepped)
    assert all(not i["before"][ACCELERATE] for i in stepped)  # type: ignore[index]
    assert not any(i["collision"] for i in shielded)
    off = accelerate_always("off")
    assert not any(i["intervened"] for i in off)
    assert all(i["applied"] == ACCELERATE for i in off)
    assert any(i["collision"] for i in off)  # seed 10: the reckless ego is hit


def test_an_episode_is_reproduced_by_its_seed() -> None:
    def episode(seed: int) -> list[tuple[object, ...]]:
        env = SumoShieldEnv("crosswalk", action_type="continuous", delay=1, duration_s=60)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(0)  # the same actions: only the scenario's seed differs
        out: list[tuple[object, ...]] = [tuple(obs)]
        for _ in range(40):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            out.append((tuple(obs), reward, info["applied"], info["intervened"]))
            if terminated or truncated:
                break
        env.close()
        return out

    first = episode(11)
    assert episode(11) == first
    assert episode(12) != first
