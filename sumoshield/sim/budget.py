"""A run's delay budget: the injected delay, the shield's bound, and the horizon it is solved to.

Delay means three things in a run, and each has one name here, in decision steps:

* ``injected``: the delay the run injects into what the shield sees of the other
  road users (the scenario's ``delay_steps``, ``--delay``);
* ``bound``: ``k``, the delay the shield is sound for (``--shield-delay``, by
  default the injected delay). A run whose injected delay exceeds it is
  *unsound* (:attr:`DelayBudget.unsound`; only with ``--allow-unsound``);
* ``horizon``: ``H``, the largest observation age the shield is asked about, so
  it is solved for every delay ``0 .. H``: ``k`` for fixed and random delays,
  ``k + L`` in drop mode, where at most ``L = max_consecutive_losses`` frames in a
  row are assumed lost (:mod:`sumoshield.runtime.delay` gives the soundness
  argument).

:meth:`DelayBudget.of` makes a run's budget from its scenario and shield options,
and it is the one constructor that checks the limits: ``bound`` in
``[0, MAX_DELAY_STEPS]`` and ``horizon`` at most
:data:`~sumoshield.shield.artifact.MAX_HORIZON`, the largest delay an artifact
holds, which the scenario's own validation, synthesis, the CLI's
``synth --delay`` and the certificate check read too. The bound shield carries
the budget (:attr:`~sumoshield.abstraction.binding.BoundShield.budget`); the
loop, the traffic shields, the recorder and a sweep read it from there, and
nothing works these numbers out again.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

from sumoshield.errors import ConfigError
from sumoshield.shield.artifact import MAX_HORIZON

if TYPE_CHECKING:
    from sumoshield.sim.scenario import Scenario

MAX_DELAY_STEPS: Final[int] = 8
"""Largest observation delay (in decision steps) a scenario may ask for, and the
largest bound a shield may be given (``--shield-delay``)."""


@dataclass(frozen=True, slots=True)
class DelayBudget:
    """The delays of one run, in decision steps (made by :meth:`of`).

    Attributes:
        injected: The delay the run injects (the scenario's ``delay_steps``).
        bound: ``k``, the delay the shield is sound for.
        losses: ``L``, the lost frames in a row the shield is solved for (the
            scenario's ``max_consecutive_losses`` in drop mode; 0 otherwise,
            since no frame is lost then).
    """

    injected: int
    bound: int
    losses: int = 0

    @classmethod
    def of(
        cls, scenario: Scenario, shield_delay: int | None = None, allow_unsound: bool = True
    ) -> DelayBudget:
        """The budget of a run of ``scenario``: its bound ``shield_delay`` (None: the
        injected delay), checked against the limits.

        Raises:
            ConfigError: If ``shield_delay`` is out of range, the horizon exceeds
                :data:`~sumoshield.shield.artifact.MAX_HORIZON`, or the injected
                delay exceeds the bound without ``allow_unsound``.
        """
        injected = scenario.delay_steps
        bound = injected if shield_delay is None else shield_delay
        if shield_delay is not None and (
            isinstance(shield_delay, bool) or not 0 <= shield_delay <= MAX_DELAY_STEPS
        ):
            raise ConfigError(
                f"The 'shield_delay' parameter of the run (--shield-delay) must be an int in "
                f"[0, {MAX_DELAY_STEPS}]. Got {shield_delay!r} instead."
            )
        losses = scenario.delay_mode.counted_losses(scenario.max_consecutive_losses)
        budget = cls(injected, bound, losses)
        of = f"scenario {scenario.source.name}"
        if budget.horizon > MAX_HORIZON:
            key = "delay_steps" if shield_delay is None else "shield_delay"
            where = of if shield_delay is None else f"the run (--shield-delay) and {of}"
            raise budget._horizon_refusal(where, key)
        if budget.unsound and not allow_unsound:
            raise ConfigError(
                f"The 'delay_steps' parameter of {of} is {injected}, above the "
                f"shield's bound {bound}; pass --allow-unsound to run it anyway."
            )
        return budget

    @staticmethod
    def check_history(of: str, delay_steps: int, losses: int) -> None:
        """A scenario's own budget (bound = injected delay, ``losses`` counted) fits
        :data:`~sumoshield.shield.artifact.MAX_HORIZON`; ``of`` names it in the message."""
        budget = DelayBudget(delay_steps, delay_steps, losses)
        if budget.horizon > MAX_HORIZON:
            raise budget._horizon_refusal(of, "delay_steps")

    def _horizon_refusal(self, of: str, key: str) -> ConfigError:
        return ConfigError(
            f"The {key!r} ({self.bound}) and 'max_consecutive_losses' ({self.losses}) parameters "
            f"of {of} add up to {self.horizon} in drop mode; they must add up to at most "
            f"{MAX_HORIZON}, the largest delay a shield is solved for."
        )

    @property
    def horizon(self) -> int:
        """``H = k + L``: the shield is solved for every delay ``0 .. H``."""
        return self.bound + self.losses

    @property
    def unsound(self) -> bool:
        """The injected delay exceeds the bound (a run only with ``--allow-unsound``)."""
        return self.injected > self.bound

    @property
    def ages(self) -> range:
        """The observation ages a run brings to the shield's tables: from the
        injected delay (at most the bound: an unsound shield reads older
        observations at its bound) up to ``L`` more when frames are lost."""
        first = min(self.injected, self.bound)
        return range(first, first + self.losses + 1)

    def read_age(self, age: int) -> int:
        """The age the shield reads an observation ``age`` steps old at: its own,
        or, for an unsound shield, at most the bound (what it would do if its
        bound were the truth)."""
        return min(age, self.bound) if self.unsound else age
