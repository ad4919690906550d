"""The reckless ego agent: it wants its target speed and ignores everyone else."""

from __future__ import annotations

from dataclasses import dataclass

LABELS = ("D", "S", "A")
"""The ego's actions: brake, keep speed, accelerate (indices into a shield's labels)."""

BRAKE, KEEP, ACCELERATE = 0, 1, 2


@dataclass(frozen=True, slots=True)
class RecklessAgent:
    """Proposes accelerate / keep / brake to reach ``target_speed_mps``.

    It never looks at other road users: right of way and pedestrians are the
    shield's problem. ``tolerance_mps`` is the band in which it keeps its speed.
    """

    target_speed_mps: float
    tolerance_mps: float = 0.5

    def propose(self, speed_mps: float) -> int:
        if speed_mps < self.target_speed_mps - self.tolerance_mps:
            return ACCELERATE
        if speed_mps > self.target_speed_mps + self.tolerance_mps:
            return BRAKE
        return KEEP
