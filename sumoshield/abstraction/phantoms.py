"""Phantoms: the cells where a road user not seen yet may be.

A road user that is not in the shield's view may still exist: it entered the
network (or the sensing range) after the observation the shield has. The
traffic shield covers it with phantoms at these cells.
"""

from __future__ import annotations

import numpy as np

from sumoshield.abstraction.derive import SumoGame, pedestrian_distance
from sumoshield.sim.scenario import RoadUserKind


def phantom_cells(game: SumoGame) -> tuple[int, ...]:
    """Cells where a road user of the game's kind not seen yet may be."""
    p = game.params
    if p.vehicle is not None:
        top = (p.vehicle.n_d - 1) * p.vehicle.n_v
        return tuple(range(top, top + p.vehicle.n_v))
    assert p.pedestrian is not None
    import sumolib
    from sumolib.geomhelper import positionAtShapeOffset

    net = sumolib.net.readNet(str(game.scenario.network), withPedestrianConnections=True)
    cells = set()
    for flow in game.scenario.flows:
        if flow.kind is not RoadUserKind.PERSON:
            continue
        edge = net.getEdge(flow.route[0])
        lane = next(la for la in edge.getLanes() if la.allows("pedestrian"))
        pos = flow.depart_pos_m if flow.depart_pos_m is not None else 0.0
        x, y = positionAtShapeOffset(lane.getShape(), min(pos, lane.getLength()))
        size = max(flow.length_m, flow.width_m)
        # Anywhere across the sidewalk's width: take the nearest point to the region.
        centre = pedestrian_distance(
            game.geometry.crossings[0],
            game.geometry.crossings[0].width_m,
            size,
            np.array(x),
            np.array(y),
        )
        nearest = max(0.0, float(centre) - lane.getWidth() / 2)
        cells.add(int(p.pedestrian.cell(np.array(nearest))))
    return tuple(sorted(cells))
