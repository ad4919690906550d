"""A scripted :class:`~sumoshield.sim.session.Simulator` for the tests of the layers above SUMO.

It lives with the tests, not in the package: the runtime loop
(:func:`sumoshield.runtime.loop.drive`) and the agents are tested on it; everything
that talks to SUMO is tested on a real session.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from sumoshield.sim.backend import EgoVerdict
from sumoshield.sim.overlay import Observed
from sumoshield.sim.signals import SignalPlan
from sumoshield.sim.snapshot import CollisionRecord, Snapshot


@dataclass
class FakeSession:
    """A scripted :class:`Simulator` for unit tests of the layers above.

    Args:
        snapshots: ``script(time_s)`` returns the snapshot at that time (or None).
        step_length_s: Time per step.
        collisions_at: Collisions to report after the step that ends at a time
            (keys rounded to 6 decimals).
        arrive_at_s: Time at which the ego counts as arrived (None: never).
    """

    script: Callable[[float], Snapshot | None]
    step_length_s: float = 0.1
    collisions_at: dict[float, tuple[CollisionRecord, ...]] = field(default_factory=dict)
    arrive_at_s: float | None = None
    accelerations: list[tuple[float, float]] = field(default_factory=list)
    verdicts: list[tuple[float, EgoVerdict]] = field(default_factory=list)
    ghosts: list[tuple[float, tuple[Observed, ...] | None]] = field(default_factory=list)
    _time: float = 0.0
    _last: tuple[CollisionRecord, ...] = ()

    @property
    def time_s(self) -> float:
        """Current (scripted) time."""
        return self._time

    @property
    def ego_departed(self) -> bool:
        """The ego is observable."""
        return self.script(self._time) is not None

    @property
    def ego_arrived(self) -> bool:
        """The scripted arrival time has passed."""
        return self.arrive_at_s is not None and self._time >= self.arrive_at_s

    def step(self) -> tuple[CollisionRecord, ...]:
        """Advance the clock; return the scripted collisions of this step."""
        self._time = round(self._time + self.step_length_s, 6)
        self._last = self.collisions_at.get(self._time, ())
        return self._last

    def observe(self) -> Snapshot | None:
        """The scripted snapshot now."""
        return self.script(self._time)

    def set_ego_speed_profile(self, acceleration_mps2: float) -> None:
        """Record the commanded acceleration with the time it was given."""
        self.accelerations.append((self._time, acceleration_mps2))

    def collisions(self) -> tuple[CollisionRecord, ...]:
        """The collisions of the last step."""
        return self._last

    def show_verdict(self, verdict: EgoVerdict, ghosts: Sequence[Observed] | None) -> None:
        """Record the verdict shown with the time it was given, and the observations."""
        self.verdicts.append((self._time, verdict))
        self.ghosts.append((self._time, None if ghosts is None else tuple(ghosts)))

    def signal_plans(self) -> Mapping[str, SignalPlan]:
        """No traffic lights."""
        return {}

    def insertions(self) -> Mapping[str, float]:
        """No insertions known (the shield keeps every scheduled vehicle's phantoms)."""
        return {}


def scripted_snapshots(snapshots: Sequence[Snapshot]) -> Callable[[float], Snapshot | None]:
    """A FakeSession script returning the latest snapshot whose time has come."""

    def script(t: float) -> Snapshot | None:
        current = None
        for s in snapshots:
            if s.time_s <= t + 1e-9:
                current = s
        return current

    return script
