"""The per-step entities of the map: the ego, the camera, the others, their ghosts and forward sets.

Every function here sends one column per entity for a whole :class:`Batch`;
:func:`send_styles` logs, once, the static styles these entities are drawn with.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

import numpy as np
import rerun as rr

from sumoshield.record import paths as P
from sumoshield.record.columns import Batch, bodies_of, boxes_columns, strips
from sumoshield.record.events import action_text
from sumoshield.record.layout import CAMERA_MARGIN_M, MAP_HALF_EXTENT_M
from sumoshield.record.scene import STRIP_POINTS, Scene, frame, oriented_boxes
from sumoshield.record.style import BLUE, FORWARD, GHOST, GREEN, LABEL_TEXT, ORANGE, RED
from sumoshield.sim.scenario import RoadUserKind, Scenario

if TYPE_CHECKING:
    from sumoshield.runtime.loop import StepRecord

ZONE_LABELS_MIN_SCALE: Final = 0.6
"""The least map scale at which the zone labels are shown (smaller: they would overlap)."""

EGO_LABEL_OFFSET_M: Final = 3.5
"""How far to the side of the ego's box (on screen, to its right) its label sits."""


def send_styles(rec: rr.RecordingStream, kinds: set[RoadUserKind]) -> None:
    """The static styles of the per-step entities (``kinds``: the scenario's flows')."""
    rec.log(
        P.MAP_EGO_LABEL,
        rr.Points2D.from_fields(colors=LABEL_TEXT, radii=0.05, show_labels=True, draw_order=30.0),
        static=True,
    )
    rec.log(
        P.MAP_OTHERS,
        rr.LineStrips2D.from_fields(colors=BLUE, radii=0.12, draw_order=20.0),
        static=True,
    )
    rec.log(
        P.MAP_GHOSTS,
        rr.LineStrips2D.from_fields(colors=GHOST, radii=0.1, draw_order=15.0),
        static=True,
    )
    # Styles only where data will follow: a Points2D style without positions
    # is an error badge in the viewer ("Points2D:positions does not exist").
    if RoadUserKind.VEHICLE in kinds:
        rec.log(
            P.MAP_FORWARD_VEHICLES,
            rr.LineStrips2D.from_fields(colors=FORWARD, draw_order=10.0),
            static=True,
        )
    if RoadUserKind.PERSON in kinds:
        rec.log(
            P.MAP_FORWARD_PEDESTRIANS,
            rr.Points2D.from_fields(colors=FORWARD, draw_order=10.0),
            static=True,
        )


def send_entities(rec: rr.RecordingStream, batch: Batch, scene: Scene, scenario: Scenario) -> None:
    """Every per-step entity of the map, for every step of ``batch``."""
    scale = send_ego(rec, batch, scene, scenario)
    send_others(rec, batch, scene, scenario)
    send_ego_label(rec, batch, scale)


def send_ego(rec: rr.RecordingStream, batch: Batch, scene: Scene, scenario: Scenario) -> np.ndarray:
    """The ego's box coloured by the decision, and the camera; returns the map's scale per step."""
    buf = batch.records
    n = len(batch)
    index = batch.index()
    egos = [s.snapshot.ego for s in buf]
    boxes = oriented_boxes(
        batch.ego_x_m,
        batch.ego_y_m,
        np.array([e.angle_deg for e in egos]),
        np.array([e.length_m for e in egos]),
        np.full(n, scenario.ego.width_m),
        np.ones(n),
    )
    colors = np.where(
        (batch.applied < 0)[:, None],
        np.array(RED),
        np.where(batch.intervened[:, None], np.array(ORANGE), np.array(GREEN)),
    ).astype(np.uint8)
    rec.send_columns(
        P.MAP_EGO,
        indexes=index,
        columns=rr.LineStrips2D.columns(strips=strips(boxes), colors=colors, radii=np.full(n, 0.2)),
    )
    # The camera: the whole map moves (and zooms out) so that the ego and
    # the nearest junction stay in the view.
    ego_xy = np.column_stack([batch.ego_x_m, -batch.ego_y_m])
    look, scale = frame(
        ego_xy, scene.static_map.junction_centres, MAP_HALF_EXTENT_M, CAMERA_MARGIN_M
    )
    rec.send_columns(
        P.MAP,
        indexes=index,
        columns=rr.Transform3D.columns(
            translation=np.column_stack([-look * scale[:, None], np.zeros(n)]).astype(np.float32),
            scale=np.repeat(scale[:, None], 3, axis=1).astype(np.float32),
        ),
    )
    # Zone labels only while the map is near full size: zoomed out, the
    # zones shrink to a point and their labels would lie on top of each other.
    rec.send_columns(
        P.MAP_ZONE_LABELS,
        indexes=index,
        columns=rr.Points2D.columns(show_labels=(scale >= ZONE_LABELS_MIN_SCALE).tolist()),
    )
    return scale


def send_ego_label(rec: rr.RecordingStream, batch: Batch, scale: np.ndarray) -> None:
    """The ego's label beside its box (a fixed distance on screen at map ``scale``)."""
    labels = [
        _ego_label(v, z, s)
        for v, z, s in zip(batch.speed_mps, batch.next_zone_m, batch.records, strict=True)
    ]
    ego_xy = np.column_stack([batch.ego_x_m, -batch.ego_y_m])
    beside = ego_xy + np.array([EGO_LABEL_OFFSET_M, 0.0]) / scale[:, None]
    rec.send_columns(
        P.MAP_EGO_LABEL,
        indexes=batch.index(),
        columns=rr.Points2D.columns(positions=beside.astype(np.float32), labels=labels),
    )


def _ego_label(speed_mps: float, gap_m: float, s: StepRecord) -> str:
    """The ego's map label: speed, distance to its next zone (NaN: none left), the intervention."""
    if gap_m >= 1:
        where = f", {gap_m:.0f} m to next zone"
    elif gap_m > 0:
        where = f", {gap_m:.1f} m to next zone"
    elif gap_m == 0:
        where = ", in a zone"
    else:
        where = ""
    intervened = s.verdict is not None and s.verdict.intervened
    change = f" · {action_text(s.proposed)}→{action_text(s.applied)}" if intervened else ""
    return f"ego {speed_mps:.1f} m/s{where}{change}"


def send_others(rec: rr.RecordingStream, batch: Batch, scene: Scene, scenario: Scenario) -> None:
    """True bodies, ghosts (delayed observations) and forward sets of every step, vectorised."""
    buf = batch.records
    index = batch.index()
    rec.send_columns(P.MAP_OTHERS, indexes=index, columns=boxes_columns(batch.others))
    views = [s.view or () for s in buf]
    ghosts = bodies_of(scene, [tuple(o.user for o in view) for view in views])
    rec.send_columns(P.MAP_GHOSTS, indexes=index, columns=boxes_columns(ghosts))

    # Forward sets: vehicles along their path from the ghost's rear to its front
    # plus the largest travel since, pedestrians a disc around the ghost.
    period = scenario.decision_period_s
    obs = [o for view in views for o in view]
    if not obs:
        return
    step_of = np.repeat(np.arange(len(buf)), [len(view) for view in views])
    users = [o.user for o in obs]
    reach = (
        np.array([o.age for o in obs], dtype=np.float64)
        * period
        * np.array([scene.top_speed_mps.get(u.stream_id, u.speed_mps) for u in users])
    )
    length = np.array([u.length_m for u in users])
    person = np.array([u.kind is RoadUserKind.PERSON for u in users])
    stream = np.array([u.stream_id for u in users])
    on_path = np.isin(stream, list(scene.streams)) & ~person
    if on_path.any():
        dist = np.array([u.dist_to_zone_m for u in users])
        paths = np.zeros((int(on_path.sum()), STRIP_POINTS, 2), dtype=np.float32)
        radii = np.zeros(len(paths), dtype=np.float32)
        sub = stream[on_path]
        for stream_id, path in scene.streams.items():
            rows = sub == stream_id
            if not rows.any():
                continue
            sel = np.flatnonzero(on_path)[rows]
            front = path.zone_entry_m - dist[sel]
            paths[rows] = path.strips(front - length[sel], front + reach[sel])
            radii[rows] = path.radius_m
        counts = np.bincount(step_of[on_path], minlength=len(buf))
        rec.send_columns(
            P.MAP_FORWARD_VEHICLES,
            indexes=index,
            columns=rr.LineStrips2D.columns(strips=strips(paths), radii=radii).partition(counts),
        )
    if person.any():
        centres = np.array([(u.x_m, -u.y_m) for u, p in zip(users, person, strict=True) if p])
        counts = np.bincount(step_of[person], minlength=len(buf))
        rec.send_columns(
            P.MAP_FORWARD_PEDESTRIANS,
            indexes=index,
            columns=rr.Points2D.columns(
                positions=centres.astype(np.float32),
                radii=(reach[person] + length[person] / 2).astype(np.float32),
            ).partition(counts),
        )
