"""SUMO speed-mode bits and who drives the other road users (session and stress mode)."""

from __future__ import annotations

import enum


class SpeedMode(enum.IntFlag):
    """SUMO's speed-mode bits (``vehicle.setSpeedMode``).

    A set bit makes SUMO *check* the named constraint and possibly alter the
    commanded speed, except :attr:`DISREGARD_JUNCTION_FOES`, which is inverted.
    """

    SAFE_SPEED = 1
    """Regard the car-following safe speed (keep a safe gap to the leader)."""
    MAX_ACCEL = 2
    """Do not accelerate more than ``accel``."""
    MAX_DECEL = 4
    """Do not decelerate more than ``decel``."""
    RIGHT_OF_WAY = 8
    """Yield to foes at intersections (right of way, incl. pedestrians)."""
    RED_LIGHT = 16
    """Brake hard rather than pass a red light."""
    DISREGARD_JUNCTION_FOES = 32
    """Ignore foes that are already inside the intersection."""
    SPEED_LIMIT = 64
    """Do not exceed the lane's speed limit times the speed factor."""


EGO_SPEED_MODE = SpeedMode.DISREGARD_JUNCTION_FOES
"""The reckless ego: no check at all, so SUMO applies exactly the commanded speed.

No safe speed, no acceleration/deceleration limits (the harness already stays
within the action's), no right of way, no red lights, ignore foes inside the
junction and pedestrians, and no lane speed limit (the harness clamps at the
ego's ``max_speed_mps``; SUMO's vType ``maxSpeed`` is the same value).
"""

STRESS_SPEED_MODE = SpeedMode.DISREGARD_JUNCTION_FOES | SpeedMode.RED_LIGHT
"""Other vehicles in stress mode: SUMO applies the stress driver's speed as is,
except that they stop at a red light they can stop before (what the shield
assumes of every driver at a traffic light, ``docs/soundness.md``)."""

IN_LANE_SPEED_MODE = (
    SpeedMode.SAFE_SPEED | SpeedMode.MAX_ACCEL | SpeedMode.RIGHT_OF_WAY | SpeedMode.RED_LIGHT
)
"""Stress-driven cars once they have merged into the ego's lanes: SUMO keeps their
safe gap to the car ahead (the ego, when they merged behind it), as it does for
every follower; they may still brake as hard as they like (no ``MAX_DECEL``)."""

STRESS_YIELD_SPEED_MODE = SpeedMode.RED_LIGHT | SpeedMode.RIGHT_OF_WAY
"""Stress mode under ``right_of_way = "minor-green"`` or ``"priority"``: they also
yield at junctions as SUMO's drivers do (SUMO's right-of-way check, foes inside the
junction included); the rest of the speed is the stress driver's."""

STRESS_RUNS_RED_SPEED_MODE = SpeedMode.DISREGARD_JUNCTION_FOES
"""Stress mode past the assumptions: red lights too are ignored."""


class OthersMode(enum.Enum):
    """Who drives the other road users."""

    SUMO = "sumo"
    """SUMO's own (polite) drivers and walkers."""
    STRESS = "stress"
    """Random bang-bang driving within the game's bounds (:mod:`.stress`)."""
