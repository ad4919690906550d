"""The recording's top-down scene as plain numpy: map, bodies and forward sets.

Everything here is a pure function of the scenario and of snapshots, vectorised
over road users, so that the sink only has to hand arrays to rerun.

Coordinates: rerun's 2D views draw y downwards, SUMO's network has y upwards,
so every point leaves this module as ``(x, -y)`` (:func:`screen`); the map then
looks like SUMO's GUI. Headings are SUMO's (degrees, 0 = north, clockwise).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sumoshield.sim.geometry import (
    ConflictGeometry,
    Interval,
    LanePath,
    _read_net,
    conflict_geometry,
)
from sumoshield.sim.scenario import RoadUserKind, Scenario

FloatArray = npt.NDArray[np.float64]

STRIP_POINTS = 12
"""Points per forward-set strip (a path segment resampled evenly)."""

PATH_SAMPLE_M = 0.5
"""Resolution of the stream paths the forward sets are cut from."""


def screen(points: FloatArray) -> FloatArray:
    """SUMO network coordinates ``(..., 2)`` to the recording's (y flipped)."""
    out = np.array(points, dtype=np.float64, copy=True)
    out[..., 1] *= -1.0
    return out


def oriented_boxes(
    x: FloatArray,
    y: FloatArray,
    angle_deg: FloatArray,
    length: FloatArray,
    width: FloatArray,
    front_reference: FloatArray,
) -> FloatArray:
    """Closed outlines ``(n, 5, 2)`` of road users' bodies, in screen coordinates.

    Args:
        x: SUMO reference points' x.
        y: Their y.
        angle_deg: SUMO headings.
        length: Body lengths (along the heading).
        width: Body widths.
        front_reference: 1 where the reference point is the front (vehicles),
            0 where it is the centre (pedestrians).
    """
    rad = np.deg2rad(angle_deg)
    hx, hy = np.sin(rad), np.cos(rad)  # heading
    nx, ny = hy, -hx  # to the right of the heading
    cx = x - hx * length / 2 * front_reference
    cy = y - hy * length / 2 * front_reference
    # Corners: front-left, front-right, rear-right, rear-left, front-left again.
    along = np.array([0.5, 0.5, -0.5, -0.5, 0.5])[None, :] * length[:, None]
    across = np.array([-0.5, 0.5, 0.5, -0.5, -0.5])[None, :] * width[:, None]
    px = cx[:, None] + hx[:, None] * along + nx[:, None] * across
    py = cy[:, None] + hy[:, None] * along + ny[:, None] * across
    return screen(np.stack([px, py], axis=-1))


@dataclass(frozen=True, slots=True)
class StreamPath:
    """A vehicle stream's path, sampled densely, for cutting forward sets from it.

    Attributes:
        coords_m: Path coordinates of the samples (increasing).
        x_m: Network x of the samples.
        y_m: Network y of the samples.
        zone_entry_m: Path coordinate of the entry of the stream's conflict zone.
        radius_m: Half the swept width (lane or body, whichever is wider).
    """

    coords_m: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    zone_entry_m: float
    radius_m: float

    @classmethod
    def of(cls, path: LanePath, zone: Interval, body_width_m: float) -> StreamPath:
        coords, points = path.samples(PATH_SAMPLE_M)
        return cls(
            coords,
            points[:, 0].copy(),
            points[:, 1].copy(),
            zone.entry_m,
            max(body_width_m, path.max_width_m) / 2,
        )

    def strips(self, lo_m: FloatArray, hi_m: FloatArray) -> FloatArray:
        """Screen polylines ``(n, STRIP_POINTS, 2)`` of the path between ``lo_m`` and ``hi_m``."""
        u = np.linspace(0.0, 1.0, STRIP_POINTS)[None, :]
        s = lo_m[:, None] + (hi_m - lo_m)[:, None] * u
        pts = np.stack(
            [np.interp(s, self.coords_m, self.x_m), np.interp(s, self.coords_m, self.y_m)], -1
        )
        return screen(pts)


@dataclass(frozen=True, slots=True)
class StaticMap:
    """The network as line strips (screen coordinates), for the static map layer.

    Attributes:
        roads: Centre lines of driving lanes (normal and internal).
        road_radii_m: Half widths of ``roads``.
        walkways: Sidewalks and walking areas.
        walkway_radii_m: Half widths of ``walkways``.
        crossings: Crossing centre lines.
        crossing_radii_m: Half widths of ``crossings``.
        ego_path: The ego's route centre line.
        zones: Conflict zones: the ego's on its path, each stream's on its path,
            the pedestrians' across the crossing.
        zone_labels: One label per zone.
        zone_label_points: Where each label goes: past the zone's exit on its
            own path, so that the labels of crossing zones lie apart.
        zone_radii_m: Half widths of ``zones``.
        centre: Middle of the conflict zones.
        junction_centres: Middle of each group of zones that lie together
            (one per junction the ego's route crosses), ``(k, 2)``: what the
            camera keeps in view with the ego.
    """

    roads: list[FloatArray]
    road_radii_m: list[float]
    walkways: list[FloatArray]
    walkway_radii_m: list[float]
    crossings: list[FloatArray]
    crossing_radii_m: list[float]
    ego_path: FloatArray
    zones: list[FloatArray]
    zone_labels: list[str]
    zone_label_points: FloatArray
    zone_radii_m: list[float]
    centre: tuple[float, float]
    junction_centres: FloatArray


def _cut(path: LanePath, zone: Interval) -> FloatArray:
    coords, points = path.samples(PATH_SAMPLE_M)
    keep = (coords >= zone.entry_m) & (coords <= zone.exit_m)
    if keep.sum() < 2:
        s = np.array([zone.entry_m, zone.exit_m])
        return screen(
            np.column_stack(
                [np.interp(s, coords, points[:, 0]), np.interp(s, coords, points[:, 1])]
            )
        )
    return screen(points[keep])


@dataclass(frozen=True, slots=True)
class Scene:
    """What the recording needs of a scenario, computed once per scenario.

    Attributes:
        geometry: The scenario's conflict geometry.
        static_map: The network as strips.
        streams: Per vehicle flow id whose path meets the ego's, its path.
        widths_m: Per flow id, the body width of its road users.
        top_speed_mps: Per flow id, the largest speed the forward set assumes.
        ego_zones: The ego's own zones on its path coordinate (one per stream's
            and crossing's conflict), in path order: a route over several
            junctions has several, and the hull of them all
            (``geometry.ego_zone``, what ``dist_to_zone_m`` is measured to)
            spans the roads between them.
    """

    geometry: ConflictGeometry
    static_map: StaticMap
    streams: dict[str, StreamPath]
    widths_m: dict[str, float]
    top_speed_mps: dict[str, float]
    ego_zones: tuple[Interval, ...] = ()

    def next_zone_m(self, dist_to_hull_m: FloatArray) -> FloatArray:
        """Per step, the ego front's distance to the next of its zones not yet passed.

        0 inside a zone, NaN once the front is past the last one.

        Args:
            dist_to_hull_m: The ego's ``dist_to_zone_m`` (to the entry of the hull).
        """
        d = np.asarray(dist_to_hull_m, dtype=np.float64)
        zones = self.ego_zones or (self.geometry.ego_zone,)
        front = self.geometry.ego_zone.entry_m - d
        entry = np.array([z.entry_m for z in zones])[None, :]
        exit_ = np.array([z.exit_m for z in zones])[None, :]
        ahead = exit_ > front[:, None]
        gap = np.where(ahead, np.maximum(entry - front[:, None], 0.0), np.inf).min(axis=1)
        return np.asarray(np.where(np.isfinite(gap), gap, np.nan), dtype=np.float64)


def geometry_of(scenario: Scenario) -> ConflictGeometry:
    """The scenario's conflict geometry, for a scene drawn outside a run (a run's
    recorder is handed its world's)."""
    return conflict_geometry(scenario)


def scene_of(
    scenario: Scenario,
    kind_top_speed_mps: tuple[tuple[RoadUserKind, float], ...] = (),
    geometry: ConflictGeometry | None = None,
) -> Scene:
    """The scene of a scenario (a few milliseconds: built for each recorded run).

    Args:
        scenario: The scenario.
        kind_top_speed_mps: The shield's top speed per kind of road user (its
            game's axis), overriding the flows' own top speeds for the forward sets.
        geometry: Its conflict geometry, the run's (None: :func:`geometry_of`).
    """
    geometry = geometry if geometry is not None else geometry_of(scenario)
    tops = dict(kind_top_speed_mps)
    streams: dict[str, StreamPath] = {}
    for flow in scenario.flows:
        conflict = geometry.vehicle_conflict(flow.id)
        if flow.kind is RoadUserKind.VEHICLE and conflict is not None:
            streams[flow.id] = StreamPath.of(conflict.path, conflict.other_zone, flow.width_m)
    return Scene(
        geometry=geometry,
        static_map=_static_map(scenario, geometry),
        streams=streams,
        widths_m={f.id: f.width_m for f in scenario.flows},
        top_speed_mps={f.id: tops.get(f.kind, f.top_speed_mps) for f in scenario.flows},
        ego_zones=tuple(
            sorted(
                {c.ego_zone for c in geometry.vehicles} | {c.ego_zone for c in geometry.crossings},
                key=lambda z: (z.entry_m, z.exit_m),
            )
        ),
    )


def _static_map(scenario: Scenario, geometry: ConflictGeometry) -> StaticMap:
    net = _read_net(scenario.network)
    roads: list[FloatArray] = []
    road_r: list[float] = []
    walks: list[FloatArray] = []
    walk_r: list[float] = []
    crossings: list[FloatArray] = []
    cross_r: list[float] = []
    for edge in net.getEdges(withInternal=True):
        function = edge.getFunction()
        for lane in edge.getLanes():
            shape = screen(np.asarray(lane.getShape(), dtype=np.float64))
            if len(shape) < 2:
                continue
            half = float(lane.getWidth()) / 2
            if function == "crossing":
                crossings.append(shape)
                cross_r.append(half)
            elif function == "walkingarea":
                walks.append(np.vstack([shape, shape[:1]]))  # a polygon outline
                walk_r.append(0.3)
            elif lane.allows("passenger"):
                roads.append(shape)
                road_r.append(half)
            else:
                walks.append(shape)
                walk_r.append(half)
    ego_path = geometry.ego_path
    _, ego_points = ego_path.samples(PATH_SAMPLE_M)
    zones = [_cut(ego_path, geometry.ego_zone)]
    labels = ["ego zone"]
    radii = [ego_path.max_width_m / 2]
    for vc in geometry.vehicles:
        zones.append(_cut(vc.path, vc.other_zone))
        labels.append(f"{vc.key} zone")
        radii.append(vc.path.max_width_m / 2)
    for cc in geometry.crossings:
        ends = np.array([cc.pedestrian_zone.entry_m, cc.pedestrian_zone.exit_m])
        pts = np.asarray(cc.origin)[None, :] + ends[:, None] * np.asarray(cc.axis)[None, :]
        zones.append(screen(pts))
        labels.append("pedestrian zone")
        radii.append(float(net.getLane(cc.crossing_lane_id).getWidth()) / 2)
    centre = np.vstack(zones).mean(axis=0)
    groups: list[list[FloatArray]] = []
    for mid in (z.mean(axis=0) for z in zones):
        near = [g for g in groups if np.hypot(*(np.mean(g, axis=0) - mid)) <= JUNCTION_RADIUS_M]
        if near:
            near[0].append(mid)
        else:
            groups.append([mid])
    return StaticMap(
        roads=roads,
        road_radii_m=road_r,
        walkways=walks,
        walkway_radii_m=walk_r,
        crossings=crossings,
        crossing_radii_m=cross_r,
        ego_path=screen(ego_points),
        zones=zones,
        zone_labels=labels,
        zone_label_points=np.array([label_point(z) for z in zones]),
        zone_radii_m=radii,
        centre=(float(centre[0]), float(centre[1])),
        junction_centres=np.array([np.mean(g, axis=0) for g in groups]),
    )


JUNCTION_RADIUS_M = 30.0
"""Zones whose middles lie this near one group's middle belong to one junction."""

LABEL_OFFSET_M = 3.0
"""How far past a zone's exit its label sits: next to the zone, apart from the others."""


def label_point(zone: FloatArray, offset_m: float = LABEL_OFFSET_M) -> FloatArray:
    """A point ``offset_m`` past the exit of a zone strip, along its direction.

    Zones that cross (the ego's and a stream's) are left on different sides, so
    their labels never lie on top of each other; and past the exit, not before
    the entry, where road users (the ego too) wait and carry labels of their own.
    """
    direction = zone[-1] - zone[0]
    norm = float(np.hypot(*direction))
    if norm == 0.0:
        return np.asarray(zone[-1], dtype=np.float64)
    return np.asarray(zone[-1] + direction / norm * offset_m, dtype=np.float64)


def frame(
    ego_xy: FloatArray,
    zone_centres: FloatArray,
    half_extent_m: float,
    margin_m: float,
    min_scale: float = 0.15,
) -> tuple[FloatArray, FloatArray]:
    """Per step, where the map view looks and how much it zooms out, so that
    the ego and the nearest conflict zone are both in view.

    The view shows ``[-half_extent_m, half_extent_m]`` on both axes around the
    origin; the map is drawn as ``scale * p - scale * look``. The view looks at
    the midpoint of the ego and its nearest zone (each zone's centre); when the
    two are too far apart for the view at full size, the map is scaled down
    just enough to keep both ``margin_m`` inside its edge (never below
    ``min_scale``).

    Args:
        ego_xy: Screen points of the ego ``(n, 2)``.
        zone_centres: Screen centres of the conflict zones ``(k, 2)``.
        half_extent_m: Half the side of the view.
        margin_m: How far inside the edge the ego and the zone stay.
        min_scale: The least scale (a very far ego is left at the edge).

    Returns:
        ``look`` ``(n, 2)`` and ``scale`` ``(n,)``.
    """
    ego = np.asarray(ego_xy, dtype=np.float64)
    zones = np.asarray(zone_centres, dtype=np.float64).reshape(-1, 2)
    gap = np.linalg.norm(ego[:, None, :] - zones[None, :, :], axis=-1)
    nearest = zones[np.argmin(gap, axis=1)]
    look = (ego + nearest) / 2
    half_span = np.abs(ego - nearest).max(axis=1) / 2
    reach = half_extent_m - margin_m
    scale = np.clip(reach / np.maximum(half_span, 1e-9), min_scale, 1.0)
    return np.asarray(look, np.float64), np.asarray(scale, np.float64)


def lane_point(scenario: Scenario, lane_id: str, pos_m: float) -> tuple[float, float] | None:
    """Screen point of a lane position (where SUMO reports a collision), if the lane exists."""
    from sumolib.geomhelper import positionAtShapeOffset

    net = _read_net(scenario.network)
    try:
        lane = net.getLane(lane_id)
    except KeyError:
        return None
    x, y = positionAtShapeOffset(lane.getShape(), min(max(pos_m, 0.0), lane.getLength()))
    return float(x), -float(y)
