"""The delay injector: what the shield knows of the other road users, and when.

Every decision step the true observations of the other road users are sent.
How they travel depends on the mode:

* **fixed**: one message per road user, arriving exactly ``k`` steps later;
* **random**: one message per road user, arriving after a seeded random number
  of steps in ``[0, k]``;
* **drop**: one *frame* per step (everything observed at that decision step, as
  a perception or V2X frame with a sequence number), arriving ``k`` steps later
  unless it is lost; a lost frame is never delivered and nothing in it is ever
  used.

The shield reads the observations taken exactly ``k`` steps ago: with any delay
up to ``k`` they have always arrived by then, so the random mode's view is the
fixed mode's (what arrives early is not used: a fresher observation cannot
enlarge a ``k``-step shield's allowed set soundly, since the next messages may
all be ``k`` steps late, and only the ``k``-step winning region guarantees that
the ego can cope with that). In drop mode, if that frame was lost, the view is
the newest older *delivered* frame, with its true age ``a > k``; road users
absent from that frame had not been seen yet and are covered by the traffic
shield's phantoms at age ``a``.

**Soundness under losses.** The assumption is that at most ``L =
max_consecutive_losses`` consecutive frames are lost. Then the newest delivered
frame at or before ``t - k`` is at most ``H = k + L`` steps old (the horizon
of the run's :class:`~sumoshield.sim.budget.DelayBudget`: the binding solves
the shield for every delay ``0..H``, and the injector keeps ``k + L + 1``
frames). A frame of age ``a`` is read against the table solved for delay ``a``:
that is exact knowledge, not a guess, so every allowed action keeps the ego safe
against every state the road user can be in now. The allowed set also stays
non-empty, by induction over the steps, for each road user (as with a fixed
delay, the intersection over several road users is not promised):

* the next frame is delivered: the new knowledge (age ``k``) refines the old one
  (the road user's frame then is among the states reachable from the old frame),
  and a shield that knows more wins wherever one that knows less does (it can
  play the older strategy), so the new knowledge state is winning at age ``k``;
* the next frame is lost too (``a < H``): the same frame, one round older. The
  maximally permissive strategy of a fixed delay does not promise that this is
  winning (a player one round further behind may need to act differently), so
  it is checked on the tables (:meth:`~sumoshield.shield.shield.Shield.loss_proof`
  for ``a = k .. H - 1``), and a run whose shield fails the check is refused up
  front with one line naming the largest ``L`` that would pass. The bundled SUMO
  shields pass it; the paper's crosswalk game does not;
* at ``a = H`` the next frame is delivered, by the assumption.

If the assumption is violated (no frame delivered within ``H`` steps, e.g.
``drop_probability = 1``), nothing is known: :meth:`DelayInjector.view` returns
None, exactly as before anything was delivered, and the traffic shield fails
closed with every other cell possible; :meth:`DelayInjector.beyond_bound` tells
such steps apart so that the run counts them.

Road users that were in a snapshot before but not in the one used have left
the network by then; road users first seen after it are covered by phantoms.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Final

import numpy as np

from sumoshield.sim.scenario import DelayMode
from sumoshield.sim.snapshot import RoadUser


@dataclass(frozen=True, slots=True)
class DelayedObservation:
    """An observation as the shield has it: ``age`` decision steps old."""

    user: RoadUser
    age: int
    stale: bool


@dataclass(frozen=True, slots=True)
class DelayedView:
    """What the shield knows of the other road users at one decision step.

    Attributes:
        age: Age of the observations, in decision steps (``k``, or more in drop
            mode when newer frames were lost); phantoms for road users not seen
            yet are placed at this age.
        observations: The road users observed then.
    """

    age: int
    observations: tuple[DelayedObservation, ...]


@dataclass(frozen=True, slots=True)
class _Frame:
    step: int
    users: tuple[RoadUser, ...]
    delivered: bool


SEED_OFFSET: Final = 7919
"""A run's injector is seeded with the scenario's seed plus this (a prime): the
random delays and losses then draw from a stream of their own, apart from the
other streams seeded from the same seed (the flows' departures,
:func:`~sumoshield.sim.routes.flow_rng`; the stress driver's choices), and the
same seed gives the same delays and losses."""


class DelayInjector:
    """Timestamped observations of the other road users, delayed and possibly lost.

    Args:
        delay_steps: ``k``, the injected delay (fixed in the fixed and drop modes,
            the largest in the random mode).
        mode: Fixed, random or drop.
        drop_probability: Loss probability of each frame (drop mode).
        seed: Seeds the random delays and losses.
        max_consecutive_losses: ``L``, the losses in a row the shield is sound
            under (drop mode); with ``k`` it sets how far back the view may reach,
            the horizon ``k + L``.
    """

    def __init__(
        self,
        delay_steps: int,
        mode: DelayMode = DelayMode.FIXED,
        drop_probability: float = 0.0,
        seed: int = 0,
        max_consecutive_losses: int = 0,
    ) -> None:
        self.delay_steps = delay_steps
        self.mode = mode
        self.drop_probability = drop_probability
        self.rng = np.random.default_rng(seed)
        self.horizon = delay_steps + mode.counted_losses(max_consecutive_losses)
        self._frames: deque[_Frame] = deque(maxlen=self.horizon + 1)

    def send(self, step: int, users: tuple[RoadUser, ...]) -> None:
        """The true observations of one decision step."""
        delivered = not (self.mode is DelayMode.DROP and self.rng.random() < self.drop_probability)
        self._frames.append(_Frame(step, users, delivered))

    def view(self, step: int) -> DelayedView | None:
        """The shield's view at ``step``; None when nothing is known.

        Nothing is known before ``k`` steps have been sent, before the first frame
        is delivered, and when no frame was delivered within the horizon ``H``
        (:meth:`beyond_bound`).
        """
        frame = self._newest_delivered(step)
        if frame is None:
            return None
        age = step - frame.step
        stale = age > self.delay_steps
        return DelayedView(age, tuple(DelayedObservation(user, age, stale) for user in frame.users))

    def beyond_bound(self, step: int) -> bool:
        """More than ``L`` frames in a row were lost: the newest delivered one
        (or the start of the run) is older than the horizon ``H``."""
        if step < self.delay_steps:
            return False
        frame = self._newest_delivered(step)
        newest = -1 if frame is None else frame.step  # the run's start counts as a frame
        return step - newest > self.horizon

    def _newest_delivered(self, step: int) -> _Frame | None:
        target = step - self.delay_steps
        for frame in reversed(self._frames):
            if frame.step > target:
                continue
            if step - frame.step > self.horizon:
                return None
            if frame.delivered:
                return frame
        return None
