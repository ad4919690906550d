"""Who proposes the ego's action: any controller, behind one small protocol.

An :class:`Agent` is called once per decision step with the ego's current state
(a :class:`~sumoshield.sim.snapshot.RoadUser`: its distance to its conflict zone,
speed, position) and the *delayed* view of the other road users (the
:class:`~sumoshield.runtime.delay.DelayedView` the shield reads, None while nothing
is known yet). It returns either

* one of the game's actions as an index (an ``int``): ``0`` D (brake at the ego's
  ``decel_mps2``), ``1`` S (keep speed), ``2`` A (accelerate at its ``accel_mps2``);
* or an acceleration in m/s² (a ``float``) within ``[-decel_mps2, accel_mps2]``,
  which is mapped to the nearest of those three accelerations (a tie goes to the
  slower action). The shield's games and the composed shield's plans are over
  exactly these three accelerations (the harness sets the ego's speed step by
  step), so any other acceleration would void the soundness argument: it is
  quantised, never applied as given.

Anything else ends the run with an :class:`~sumoshield.errors.AgentError` naming the
controller and the value: an exception raised by it, NaN or an infinity, an index
outside 0..2, an acceleration outside the ego's bounds, a ``bool`` or anything that
is not a number. The shield (if the run has one) then judges the action as it
judges the reckless agent's.

``sumoshield run --agent MODULE:FACTORY`` loads one (:func:`load_agent`):
``MODULE`` is an importable module (``package.module``, found on ``sys.path``, so
``PYTHONPATH`` for one outside an installed package) or a ``.py`` file's path, and
``FACTORY`` is called with the loaded :class:`~sumoshield.sim.scenario.Scenario`
(its overrides applied: delay, seed, duration) and returns the agent.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import numbers
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

from sumoshield.errors import AgentError
from sumoshield.games.longitudinal import TRAFFIC_LABELS
from sumoshield.runtime.delay import DelayedView
from sumoshield.sim.scenario import EgoSpec, Scenario
from sumoshield.sim.snapshot import RoadUser

BRAKE, KEEP, ACCELERATE = 0, 1, 2


@runtime_checkable
class Agent(Protocol):
    """A controller of the ego (see the module docstring for what it may return)."""

    def propose(self, ego: RoadUser, view: DelayedView | None) -> int | float:
        """The ego's action index, or an acceleration in m/s², for this decision step."""
        ...


@dataclass(frozen=True, slots=True)
class RecklessAgent:
    """Proposes accelerate / keep / brake to reach ``target_speed_mps``.

    It never looks at other road users: right of way and pedestrians are the
    shield's problem. ``tolerance_mps`` is the band in which it keeps its speed.
    """

    target_speed_mps: float
    tolerance_mps: float = 0.5

    def propose(self, ego: RoadUser, view: DelayedView | None = None) -> int:
        if ego.speed_mps < self.target_speed_mps - self.tolerance_mps:
            return ACCELERATE
        if ego.speed_mps > self.target_speed_mps + self.tolerance_mps:
            return BRAKE
        return KEEP


@dataclass(frozen=True, slots=True)
class NamedAgent:
    """An agent with the name its errors are reported under (``--agent``'s value)."""

    name: str
    agent: Agent

    def propose(self, ego: RoadUser, view: DelayedView | None) -> int | float:
        return self.agent.propose(ego, view)


def agent_name(agent: Agent) -> str:
    """How errors name an agent: a :class:`NamedAgent`'s name, else its class."""
    if isinstance(agent, NamedAgent):
        return agent.name
    cls = type(agent)
    return f"{cls.__module__}.{cls.__qualname__}"


def action_of(value: object, ego: EgoSpec) -> int:
    """The game's action for an agent's output (raises :class:`ValueError` saying
    why not; :func:`propose` turns that into an :class:`AgentError`)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"a {type(value).__name__}, not a number")
    if isinstance(value, numbers.Integral):
        index = int(value)
        if not 0 <= index < len(TRAFFIC_LABELS):
            raise ValueError("not an action index (0 D, 1 S, 2 A)")
        return index
    a = float(value)
    if not math.isfinite(a):
        raise ValueError("not a finite acceleration")
    if not -ego.decel_mps2 <= a <= ego.accel_mps2:
        raise ValueError(
            f"outside the ego's acceleration bounds [{-ego.decel_mps2:g}, {ego.accel_mps2:g}] m/s²"
        )
    return nearest_action(a, ego)


def nearest_action(acceleration_mps2: float, ego: EgoSpec) -> int:
    """The action whose acceleration (``-decel_mps2``, 0, ``accel_mps2``) is nearest;
    the slower on a tie."""
    levels = ego.action_accelerations_mps2
    return min(range(len(levels)), key=lambda i: (abs(levels[i] - acceleration_mps2), i))


def propose(
    agent: Agent, ego: RoadUser, view: DelayedView | None, spec: EgoSpec, time_s: float
) -> int:
    """The agent's action at the decision step at ``time_s``, checked; one
    :class:`AgentError` line naming the agent and the value otherwise."""
    try:
        value = agent.propose(ego, view)
    except Exception as exc:  # a user's controller: any failure is its, reported as such
        raise AgentError(
            f"Controller {agent_name(agent)} raised {type(exc).__name__} at t = {time_s:g} s: {exc}"
        ) from exc
    try:
        return action_of(value, spec)
    except ValueError as exc:
        raise AgentError(
            f"Controller {agent_name(agent)} returned {value!r} at t = {time_s:g} s: {exc} "
            "(an agent returns an action index 0, 1, 2 or an acceleration in m/s²)."
        ) from None


def load_agent(spec: str, scenario: Scenario) -> NamedAgent:
    """``--agent MODULE:FACTORY``: import ``MODULE`` (a module name or a ``.py`` file),
    call ``FACTORY(scenario)`` and check that it returned an :class:`Agent`."""
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise AgentError(
            f"--agent must be MODULE:FACTORY (a module or .py file, and a callable in it "
            f"that takes the scenario and returns the agent). Got {spec!r} instead."
        )
    factory = _factory(spec, module_name, attr)
    try:
        agent = factory(scenario)
    except Exception as exc:  # the user's factory
        raise AgentError(f"Controller factory {spec} raised {type(exc).__name__}: {exc}") from exc
    if not isinstance(agent, Agent):
        raise AgentError(
            f"Controller factory {spec} returned {agent!r}, which has no propose(ego, view) method."
        )
    return NamedAgent(spec, agent)


def _factory(spec: str, module_name: str, attr: str) -> Callable[[Scenario], object]:
    try:
        if module_name.endswith(".py"):
            path = Path(module_name)
            if not path.is_file():
                raise AgentError(f"--agent {spec}: no file {path}.")
            mod_spec = importlib.util.spec_from_file_location(
                f"_sumoshield_agent_{path.stem}", path
            )
            if mod_spec is None or mod_spec.loader is None:
                raise AgentError(f"--agent {spec}: {path} cannot be loaded as a module.")
            module = importlib.util.module_from_spec(mod_spec)
            sys.modules[mod_spec.name] = module  # dataclasses and pickle look it up there
            mod_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(module_name)
    except AgentError:
        raise
    except Exception as exc:  # the user's module failed to import
        raise AgentError(
            f"--agent {spec}: importing {module_name} raised {type(exc).__name__}: {exc}"
        ) from exc
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise AgentError(f"--agent {spec}: {module_name} has no callable {attr!r}.")
    return factory  # type: ignore[no-any-return]
