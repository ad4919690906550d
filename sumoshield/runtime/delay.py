"""The delay injector: what the shield knows of the other road users, and when.

Every decision step the true observations of the other road users are sent as
timestamped messages, one per road user. A message arrives after a delay that
depends on the mode: exactly ``k`` steps (fixed), a seeded random number of
steps in ``[0, k]`` (random), or ``k`` steps unless it is lost (drop).

The shield reads, for each road user, the observation taken exactly ``k``
steps ago: with any delay up to ``k`` it has always arrived by then. (A fresher
one cannot enlarge a ``k``-step shield's allowed set soundly: the next messages
may all be ``k`` steps late, and only the ``k``-step winning region guarantees
that the ego can cope with that.) If that message was lost, the newest older
delivered observation is used, with its true age, and the view is marked stale;
the shield then needs a strategy for that larger delay or fails closed.

Road users that were in a snapshot before but not in the one ``k`` steps ago
have left the network by then. Road users first seen within the last ``k``
steps are not in the view at all: the shield covers them with its phantoms.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from sumoshield.sim.scenario import DelayMode
from sumoshield.sim.snapshot import RoadUser


@dataclass(frozen=True, slots=True)
class DelayedObservation:
    """An observation as the shield has it: ``age`` decision steps old."""

    user: RoadUser
    age: int
    stale: bool


class DelayInjector:
    """Per-road-user queues of timestamped observations.

    Args:
        delay_steps: ``k``, the delay bound (fixed delay in the fixed and drop modes).
        mode: Fixed, random or drop.
        drop_probability: Loss probability of each message (drop mode).
        seed: Seeds the random delays and losses.
        keep_steps: How many past steps to remember (at least ``k + 1``).
    """

    def __init__(
        self,
        delay_steps: int,
        mode: DelayMode = DelayMode.FIXED,
        drop_probability: float = 0.0,
        seed: int = 0,
        keep_steps: int | None = None,
    ) -> None:
        self.k = delay_steps
        self.mode = mode
        self.drop_probability = drop_probability
        self.rng = np.random.default_rng(seed)
        self.keep = max(keep_steps or 0, delay_steps + 1)
        # step -> {uid: (user, arrival step or None if lost)}
        self._sent: deque[tuple[int, dict[str, tuple[RoadUser, int | None]]]] = deque()

    def send(self, step: int, users: tuple[RoadUser, ...]) -> None:
        """The true observations of one decision step."""
        messages: dict[str, tuple[RoadUser, int | None]] = {}
        for user in users:
            if self.mode is DelayMode.RANDOM:
                arrival: int | None = step + int(self.rng.integers(0, self.k + 1))
            else:
                arrival = step + self.k
            if self.mode is DelayMode.DROP and self.rng.random() < self.drop_probability:
                arrival = None
            messages[user.id] = (user, arrival)
        self._sent.append((step, messages))
        while len(self._sent) > self.keep:
            self._sent.popleft()

    def view(self, step: int) -> tuple[DelayedObservation, ...] | None:
        """The shield's view at ``step``; None before ``k`` steps have been sent."""
        target = step - self.k
        snapshots = {s: m for s, m in self._sent}
        if target not in snapshots:
            return None
        out = []
        for uid, (user, arrival) in snapshots[target].items():
            if arrival is not None and arrival <= step:
                out.append(DelayedObservation(user, self.k, stale=False))
                continue
            older = self._latest_older(uid, target, step)
            if older is not None:
                out.append(older)
            else:  # nothing delivered at all: as old as our memory reaches
                out.append(DelayedObservation(user, self.keep + self.k, stale=True))
        return tuple(out)

    def _latest_older(self, uid: str, target: int, step: int) -> DelayedObservation | None:
        for s, messages in reversed(self._sent):
            if s >= target:
                continue
            entry = messages.get(uid)
            if entry is not None and entry[1] is not None and entry[1] <= step:
                return DelayedObservation(entry[0], step - s, stale=True)
        return None


DROP_MARGIN_STEPS = 3
"""Extra delays a shield is solved for when messages may be lost."""


def history_horizon(bound: int, mode: DelayMode) -> int:
    """The largest observation age a run can ask the shield about (solved for 0 .. this)."""
    return bound + (DROP_MARGIN_STEPS if mode is DelayMode.DROP else 0)
