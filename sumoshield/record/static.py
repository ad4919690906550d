"""The static scene: roads, walkways, crossings, the ego's path and the conflict zones.

Logged once, at the start of a recording; the camera
(:func:`~sumoshield.record.entities.send_ego`) moves the whole map afterwards.
"""

from __future__ import annotations

from typing import Any

import rerun as rr

from sumoshield.record import paths as P
from sumoshield.record.scene import StaticMap
from sumoshield.record.style import CROSSING, EGO_PATH, ROAD, WALK, ZONE, ZONE_LABEL


def send_scene(rec: rr.RecordingStream, m: StaticMap) -> None:
    """The network as strips, the ego's path, the zones and their labels."""
    layers: list[tuple[str, list[Any], Any, tuple[int, int, int, int], bool]] = [
        # entity, strips, radii, colour, drawn even when empty
        (P.MAP_ROADS, m.roads, m.road_radii_m, ROAD, True),
        (P.MAP_WALKWAYS, m.walkways, m.walkway_radii_m, WALK, False),
        (P.MAP_CROSSINGS, m.crossings, m.crossing_radii_m, CROSSING, False),
        (P.MAP_EGO_PATH, [m.ego_path], 0.15, EGO_PATH, True),
        (P.MAP_ZONES, m.zones, m.zone_radii_m, ZONE, True),
    ]
    # Drawn in this order, one above the other (draw_order 1, 2, 3, ...).
    for order, (path, strips, radii, colour, always) in enumerate(layers, start=1):
        if always or strips:
            rec.log(
                path,
                rr.LineStrips2D(strips, radii=radii, colors=colour, draw_order=float(order)),
                static=True,
            )
    rec.log(
        P.MAP_ZONE_LABELS,
        rr.Points2D(
            m.zone_label_points,
            labels=m.zone_labels,
            radii=0.5,
            colors=ZONE_LABEL,
            draw_order=6.0,  # show_labels per step (a static one would win over it)
        ),
        static=True,
    )
