"""Colours of the recording's entities, named in one place (RGBA)."""

from __future__ import annotations

from typing import Final

GREEN: Final = (60, 190, 90, 255)
ORANGE: Final = (255, 140, 0, 255)
RED: Final = (230, 30, 30, 255)
BLUE: Final = (70, 130, 230, 255)
GHOST: Final = (170, 170, 170, 140)
FORWARD: Final = (250, 210, 40, 70)
ZONE: Final = (230, 60, 60, 90)
ZONE_LABEL: Final = (230, 60, 60, 255)
ROAD: Final = (75, 75, 80, 255)
WALK: Final = (140, 140, 140, 255)
CROSSING: Final = (235, 235, 235, 255)
EGO_PATH: Final = (60, 190, 90, 160)
LABEL_TEXT: Final = (15, 15, 15, 255)
"""Label text: rerun draws a label in its entity's colour on a light box."""
