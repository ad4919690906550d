"""The static scene: roads, walkways, crossings, the ego's path and the conflict zones.

Logged once, at the start of a recording; the camera
(:func:`~sumoshield.record.entities.send_ego`) moves the whole map afterwards.
"""

from __future__ import annotations

import rerun as rr

from sumoshield.record import paths as P
from sumoshield.record.scene import StaticMap
from sumoshield.record.style import CROSSING, EGO_PATH, ROAD, WALK, ZONE, ZONE_LABEL


def send_scene(rec: rr.RecordingStream, m: StaticMap) -> None:
    """The network as strips, the ego's path, the zones and their labels."""
    rec.log(
        P.MAP_ROADS,
        rr.LineStrips2D(m.roads, radii=m.road_radii_m, colors=ROAD, draw_order=1.0),
        static=True,
    )
    if m.walkways:
        rec.log(
            P.MAP_WALKWAYS,
            rr.LineStrips2D(m.walkways, radii=m.walkway_radii_m, colors=WALK, draw_order=2.0),
            static=True,
        )
    if m.crossings:
        rec.log(
            P.MAP_CROSSINGS,
            rr.LineStrips2D(m.crossings, radii=m.crossing_radii_m, colors=CROSSING, draw_order=3.0),
            static=True,
        )
    rec.log(
        P.MAP_EGO_PATH,
        rr.LineStrips2D([m.ego_path], radii=0.15, colors=EGO_PATH, draw_order=4.0),
        static=True,
    )
    rec.log(
        P.MAP_ZONES,
        rr.LineStrips2D(m.zones, radii=m.zone_radii_m, colors=ZONE, draw_order=5.0),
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
