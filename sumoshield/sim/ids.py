"""The SUMO ids the harness gives its own ego, named in one place.

The ego is the vehicle ``EGO_ID`` of type ``EGO_TYPE`` in the route file the
harness writes (:mod:`sumoshield.sim.routes`); the session finds it by that id
(:mod:`sumoshield.sim.session`), the ego is its own stream in a snapshot
(``stream_id == EGO_ID``), and collision records name it so. No flow of a
scenario and no road user of its demand files may take either name
(:mod:`sumoshield.sim.scenario`, :mod:`sumoshield.sim.demand`).
"""

from __future__ import annotations

from typing import Final

EGO_ID: Final = "ego"
"""The ego's SUMO vehicle id, and its stream id in snapshots."""

EGO_TYPE: Final = "ego_type"
"""The ego's SUMO vType id."""
