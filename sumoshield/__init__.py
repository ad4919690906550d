"""sumoshield: delay-resilient safety shields for SUMO traffic simulations.

What a script needs is here; each name is imported on first use, so that
``import sumoshield`` stays cheap and the game core loads without SUMO.

* :func:`load_scenario` reads a scenario (a bundled name such as
  ``"intersection"`` or ``"crosswalk"``, or a TOML file of your own);
  :meth:`Scenario.with_overrides` changes its delay, seed or density.
* :class:`RunConfig` says how to run it (shielded or not, the information model,
  who drives the other road users, who drives the ego: the reckless agent, SUMO's
  driver or any :class:`Agent` of yours); :func:`run` runs it and
  returns a :class:`RunResult` (collisions, arrival, travel time,
  interventions, ...).
* :func:`run_sweep` runs a sweep file; :func:`read_sweep` opens a sweep's stored
  runs as a pandas DataFrame.

>>> import sumoshield
>>> scenario = sumoshield.load_scenario("crosswalk").with_overrides(delay=2, seed=1)
>>> scenario.delay_steps, [f.id for f in scenario.flows]
(2, ['south_north', 'north_south'])
>>> result = sumoshield.run(sumoshield.RunConfig(scenario))
>>> result.collisions, result.empty_allowed_steps
(0, 0)
>>> result.as_json()["assumptions"]
'pedestrians=route-following'
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from sumoshield._version import __version__

if TYPE_CHECKING:
    from sumoshield.api import read_sweep, run, run_sweep
    from sumoshield.runtime.agent import Agent
    from sumoshield.runtime.loop import EgoDriver, RunConfig, RunResult
    from sumoshield.sim.modes import OthersMode
    from sumoshield.sim.scenario import Scenario, load_scenario
    from sumoshield.sweep.driver import SweepOutcome

_EXPORTS: dict[str, str] = {
    "Agent": "sumoshield.runtime.agent",
    "load_scenario": "sumoshield.sim.scenario",
    "Scenario": "sumoshield.sim.scenario",
    "RunConfig": "sumoshield.runtime.loop",
    "RunResult": "sumoshield.runtime.loop",
    "EgoDriver": "sumoshield.runtime.loop",
    "OthersMode": "sumoshield.sim.modes",
    "run": "sumoshield.api",
    "run_sweep": "sumoshield.api",
    "read_sweep": "sumoshield.api",
    "SweepOutcome": "sumoshield.sweep.driver",
}

__all__ = [
    "Agent",
    "EgoDriver",
    "OthersMode",
    "RunConfig",
    "RunResult",
    "Scenario",
    "SweepOutcome",
    "__version__",
    "load_scenario",
    "read_sweep",
    "run",
    "run_sweep",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'sumoshield' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
