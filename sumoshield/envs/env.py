"""A Gymnasium environment: one scenario, the ego as the agent, the shield in the loop.

Each ``step`` is one decision period of the scenario (0.5 s in the bundled ones),
run through the same stages as ``sumoshield run``
(:class:`~sumoshield.runtime.loop.EgoControl`): observe → delay → the shield's
allowed set → the agent's action → shield → actuate → SUMO steps.

**Observation** (a flat ``Box`` of ``float32``, :data:`EGO_FEATURES` then
:data:`ROAD_USER_FEATURES` for each of ``n_road_users`` slots):

* the ego, as it is now: ``dist_to_zone_m`` (front to the entry of its conflict
  zone along its route: positive before, negative inside and past),
  ``speed_mps``, ``in_zone`` (1 in the hull of its zones), ``view_known`` (0
  while nothing is known: the first ``delay`` steps), ``view_age_steps`` (how
  old the observations of the others are, in decision steps);
* the other road users as the *delayed* view has them (the
  :class:`~sumoshield.runtime.delay.DelayInjector`'s, the one the shield reads),
  the nearest first (by distance from the ego now to their observed position),
  padded with zeros: ``present`` (1 for a road user, 0 for padding),
  ``is_person``, ``dist_to_zone_m`` (to its own conflict zone), ``speed_mps``,
  ``dx_m`` and ``dy_m`` (its observed position minus the ego's current one).
  Distances are clipped to ±:data:`CLIP_M` (a vehicle only ever in the ego's
  lanes has an infinite distance to a zone: it reads as ``CLIP_M``).

**Actions.** ``action_type="discrete"``: ``Discrete(3)``, the game's D (brake),
S (keep speed), A (accelerate). ``"continuous"``: ``Box(-1, 1, (1,))``, a
normalised acceleration (the symmetric range learners expect): ``u < 0`` is
``u * decel_mps2``, ``u >= 0`` is ``u * accel_mps2`` (m/s², the ego's bounds),
clipped to ``[-1, 1]`` and mapped to the nearest of the three
(:func:`~sumoshield.runtime.agent.nearest_action`: the shield's games are over
exactly those accelerations).

**Shield.** Every step's ``info["action_mask"]`` is the shield's allowed set for
the *next* action (a bool array over D, S, A), and :meth:`SumoShieldEnv.action_masks`
returns it (sb3-contrib's MaskablePPO convention; when nothing is allowed it
returns all True, since any action then ends in the fail-safe, while
``info["action_mask"]`` stays all False). ``shield="substitute"`` (the paper's
setting, the default): a disallowed action is replaced by the shield's
(``info["intervened"]``), an empty set by the fail-safe. ``shield="off"``: the
agent's action is applied as given (an unshielded learner; the mask is still
reported, and ``intervened`` is always False).

**Reward** (:class:`RewardWeights`): ``progress_per_m`` per metre the ego
advanced along its route in the step, ``arrival`` once on reaching the end of
its route, ``collision`` (negative) once on a collision, ``waiting``
(negative) per step at which the ego was slower than
:data:`~sumoshield.runtime.loop.STOPPED_MPS`. With the defaults, the shielded
reckless agent scores 5.4 to 5.9 on the bundled intersection over seeds 0–4
where it arrives (3.4 on the seed where it is held back until the end).

**Episodes.** ``terminated`` when the ego arrives or collides; ``truncated`` at
the scenario's duration (``duration_s`` overrides it). ``reset(seed=s)`` runs
the scenario with seed ``s`` (SUMO's and the delay injector's), so an episode is
reproduced by its seed; ``reset()`` without one draws the next seed from the
environment's generator. ``info`` carries ``action_mask``, ``intervened``,
``collision``, ``arrived``, ``time_s``, ``seed``, and after a step ``applied``
(the action index applied, -1 for the fail-safe).

**One SUMO per process.** libsumo holds one simulation per process: an
environment closes its SUMO session on :meth:`close` and before each new
:meth:`reset`, and two environments must not live in one process. Vectorised
training uses subprocesses: ``gymnasium.vector.AsyncVectorEnv(fns,
context="spawn")`` (:func:`sumoshield.envs.make_vector`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.errors import ConfigError
from sumoshield.games.longitudinal import TRAFFIC_LABELS
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.agent import nearest_action
from sumoshield.runtime.loop import (
    STOPPED_MPS,
    EgoControl,
    Perception,
    RunConfig,
    bind,
    ego_collisions,
)
from sumoshield.sim.scenario import RoadUserKind, Scenario, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession

EGO_FEATURES = ("dist_to_zone_m", "speed_mps", "in_zone", "view_known", "view_age_steps")
"""The ego's part of an observation, in order."""

ROAD_USER_FEATURES = ("present", "is_person", "dist_to_zone_m", "speed_mps", "dx_m", "dy_m")
"""Each road-user slot of an observation, in order."""

CLIP_M = 1000.0
"""Distances and offsets in an observation are clipped to ±this."""

MAX_SPEED_MPS = 100.0
MAX_AGE_STEPS = 64.0

ActionType = Literal["discrete", "continuous"]
ShieldMode = Literal["substitute", "off"]


@dataclass(frozen=True, slots=True)
class RewardWeights:
    """The reward's terms (see the module docstring)."""

    progress_per_m: float = 0.01
    arrival: float = 1.0
    collision: float = -10.0
    waiting: float = -0.01


class SumoShieldEnv(gym.Env[np.ndarray, Any]):
    """One scenario as a Gymnasium environment (see the module docstring).

    Args:
        scenario: A bundled scenario's name, a scenario TOML path, or a loaded
            :class:`~sumoshield.sim.scenario.Scenario`.
        action_type: ``"discrete"`` (D/S/A) or ``"continuous"`` (an acceleration).
        shield: ``"substitute"`` (the shield replaces a disallowed action) or
            ``"off"`` (the action is applied; the mask is only reported).
        delay: The injected observation delay in decision steps (default: the
            scenario's ``delay_steps``); the shield is bound for it.
        duration_s: Simulated seconds from the scenario's begin (default: its
            ``duration_s``); the episode is truncated there.
        n_road_users: Road-user slots in an observation (the nearest ones).
        info_model: The shield's information model.
        others: SUMO's drivers and walkers, or the stress driver.
        reward: The reward's terms.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (gymnasium's shape)

    def __init__(
        self,
        scenario: str | Path | Scenario,
        action_type: ActionType = "discrete",
        shield: ShieldMode = "substitute",
        delay: int | None = None,
        duration_s: float | None = None,
        n_road_users: int = 8,
        info_model: InfoModel | str = InfoModel.EGO_EXACT,
        others: OthersMode | str = OthersMode.SUMO,
        reward: RewardWeights = RewardWeights(),
    ) -> None:
        base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        base = base.with_overrides(delay=delay)
        if duration_s is not None:
            if not base.ego.depart_s - base.begin_s < duration_s:
                raise ConfigError(
                    f"The 'duration_s' parameter of the environment must be more than "
                    f"{base.ego.depart_s - base.begin_s:g} s (the ego of scenario "
                    f"{base.source.name} departs then). Got {duration_s!r} instead."
                )
            base = dataclasses.replace(base, duration_s=float(duration_s))
        if action_type not in ("discrete", "continuous"):
            raise ConfigError(
                f"The 'action_type' parameter of the environment must be 'discrete' or "
                f"'continuous'. Got {action_type!r} instead."
            )
        if shield not in ("substitute", "off"):
            raise ConfigError(
                f"The 'shield' parameter of the environment must be 'substitute' or 'off'. "
                f"Got {shield!r} instead."
            )
        if isinstance(n_road_users, bool) or not isinstance(n_road_users, int) or n_road_users < 0:
            raise ConfigError(
                f"The 'n_road_users' parameter of the environment must be an int >= 0. "
                f"Got {n_road_users!r} instead."
            )
        self.base_scenario = base
        self.action_type = action_type
        self.shield_mode = shield
        self.n_road_users = n_road_users
        self.info_model = InfoModel(info_model)
        self.others = OthersMode(others)
        self.reward_weights = reward
        self.cache = ShieldCache()
        self.action_space: spaces.Space[Any]
        if action_type == "discrete":
            self.action_space = spaces.Discrete(len(TRAFFIC_LABELS))
        else:
            self.action_space = spaces.Box(np.float32(-1.0), np.float32(1.0), (1,), np.float32)
        self.observation_space = observation_space(n_road_users)
        self._stack = contextlib.ExitStack()
        self._control: EgoControl | None = None
        self._seen: Perception | None = None
        self._obs: np.ndarray = np.zeros(self.observation_space.shape, np.float32)
        self.scenario = base

    @property
    def control(self) -> EgoControl | None:
        """The episode's stages (:class:`~sumoshield.runtime.loop.EgoControl`: its
        counts of interventions and decision times); None before :meth:`reset`."""
        return self._control

    @property
    def perception(self) -> Perception | None:
        """What the next action is decided on: the ego's snapshot, the delayed view,
        the shield's allowed set; None before :meth:`reset`."""
        return self._seen

    # -- the Gymnasium API ------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._end_session()
        episode_seed = seed if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        sc = self.base_scenario.with_overrides(seed=episode_seed)
        self.scenario = sc
        config = RunConfig(sc, shielded=True, info_model=self.info_model, others=self.others)
        shield = bind(config, self.cache, quiet=True)
        session = SumoSession(
            sc,
            self.others,
            geometry=self.cache.world(sc).geometry,
            stress_walk_min_mps=0.0 if shield is None else shield.keep_walking_mps,
        )
        sim = self._stack.enter_context(session)
        try:
            self._control = EgoControl(config, shield, sim)
            snap = None
            while sim.time_s < sc.end_s:
                snap = sim.observe() if sim.ego_departed else None
                if snap is not None:
                    break
                sim.step()
            if snap is None:
                raise ConfigError(
                    f"The ego of scenario {sc.source.name} is not in the network before its "
                    f"end ({sc.end_s:g} s); nothing to control."
                )
        except BaseException:
            self._end_session()
            raise
        self._seen = self._control.perceive(snap)
        self._obs = self._observe(self._seen)
        return self._obs, self._info(self._seen, None, collision=False, arrived=False)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._control is None or self._seen is None:
            raise gym.error.ResetNeeded("Call reset() before step().")
        control, seen, w = self._control, self._seen, self.reward_weights
        proposed = self._action_index(action)
        decision = control.act(seen, proposed, enforce=self.shield_mode == "substitute")
        collisions, arrived_at = control.advance()
        collision = bool(ego_collisions(collisions))
        arrived = arrived_at is not None and not collision
        ego_before = seen.snapshot.ego
        reward = w.waiting * (ego_before.speed_mps < STOPPED_MPS)
        reward += w.collision * collision + w.arrival * arrived
        sim = control.sim
        terminated = collision or arrived_at is not None
        truncated = not terminated and sim.time_s >= self.scenario.end_s
        nxt = None if terminated else sim.observe()
        if nxt is not None:
            reward += w.progress_per_m * (ego_before.dist_to_zone_m - nxt.ego.dist_to_zone_m)
            self._seen = control.perceive(nxt)
            self._obs = self._observe(self._seen)
        elif not terminated:
            truncated = True  # SUMO has no ego any more, and it did not arrive
        info = self._info(self._seen, decision.applied, collision, arrived)
        info["intervened"] = decision.applied != proposed
        return self._obs, float(reward), terminated, truncated, info

    def close(self) -> None:
        self._end_session()
        super().close()

    def action_masks(self) -> np.ndarray:
        """The shield's allowed actions for the next step (all True when none is
        allowed: any action then ends in the fail-safe)."""
        mask = self._mask(self._seen)
        return mask if mask.any() else np.ones_like(mask)

    # -- helpers ------------------------------------------------------------------
    def _end_session(self) -> None:
        self._control = None
        self._seen = None
        self._stack.close()

    def _action_index(self, action: Any) -> int:
        if self.action_type == "discrete":
            index = int(np.asarray(action).reshape(()))
            if not 0 <= index < len(TRAFFIC_LABELS):
                raise ValueError(f"action {action!r} is not in Discrete({len(TRAFFIC_LABELS)})")
            return index
        ego = self.scenario.ego
        u = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        if math.isnan(u):
            raise ValueError(f"action {action!r} is NaN")
        u = min(max(u, -1.0), 1.0)
        return nearest_action(u * (ego.decel_mps2 if u < 0 else ego.accel_mps2), ego)

    @staticmethod
    def _mask(seen: Perception | None) -> np.ndarray:
        allowed = 0 if seen is None else seen.allowed
        return np.array(
            [bool(allowed >> a & 1) for a in range(len(TRAFFIC_LABELS))], dtype=np.bool_
        )

    def _info(
        self, seen: Perception | None, applied: int | None, collision: bool, arrived: bool
    ) -> dict[str, Any]:
        info: dict[str, Any] = {
            "action_mask": self._mask(seen),
            "intervened": False,
            "collision": collision,
            "arrived": arrived,
            "time_s": 0.0 if self._control is None else self._control.sim.time_s,
            "seed": self.scenario.seed,
        }
        if applied is not None:  # a step's (a vector env merges values of one type per key)
            info["applied"] = applied
        return info

    def _observe(self, seen: Perception) -> np.ndarray:
        return observation(seen, self.n_road_users)


def observation_space(n_road_users: int) -> spaces.Box:
    """The observation's ``Box`` (bounds per feature, :data:`EGO_FEATURES` then
    :data:`ROAD_USER_FEATURES` per slot)."""
    ego_lo = [-CLIP_M, 0.0, 0.0, 0.0, 0.0]
    ego_hi = [CLIP_M, MAX_SPEED_MPS, 1.0, 1.0, MAX_AGE_STEPS]
    user_lo = [0.0, 0.0, -CLIP_M, 0.0, -CLIP_M, -CLIP_M]
    user_hi = [1.0, 1.0, CLIP_M, MAX_SPEED_MPS, CLIP_M, CLIP_M]
    lo = np.array(ego_lo + user_lo * n_road_users, dtype=np.float32)
    hi = np.array(ego_hi + user_hi * n_road_users, dtype=np.float32)
    return spaces.Box(lo, hi, dtype=np.float32)


def observation(seen: Perception, n_road_users: int) -> np.ndarray:
    """One step's observation (see the module docstring for the layout)."""
    ego = seen.snapshot.ego
    view = seen.view
    out = np.zeros(len(EGO_FEATURES) + n_road_users * len(ROAD_USER_FEATURES), np.float32)
    out[: len(EGO_FEATURES)] = (
        _clip(ego.dist_to_zone_m),
        min(ego.speed_mps, MAX_SPEED_MPS),
        float(ego.in_zone),
        float(view is not None),
        0.0 if view is None else min(float(view.age), MAX_AGE_STEPS),
    )
    if view is None or n_road_users == 0:
        return out
    users = sorted(
        (o.user for o in view.observations),
        key=lambda u: (math.hypot(u.x_m - ego.x_m, u.y_m - ego.y_m), u.id),
    )[:n_road_users]
    for i, u in enumerate(users):
        start = len(EGO_FEATURES) + i * len(ROAD_USER_FEATURES)
        out[start : start + len(ROAD_USER_FEATURES)] = (
            1.0,
            float(u.kind is RoadUserKind.PERSON),
            _clip(u.dist_to_zone_m),
            min(u.speed_mps, MAX_SPEED_MPS),
            _clip(u.x_m - ego.x_m),
            _clip(u.y_m - ego.y_m),
        )
    return out


def _clip(value_m: float) -> float:
    return float(min(max(value_m, -CLIP_M), CLIP_M))
