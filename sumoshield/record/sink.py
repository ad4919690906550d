"""The rerun sink: a run's steps, buffered and sent in columns to a file or a viewer.

Per step the sink only keeps the :class:`~sumoshield.runtime.loop.StepRecord`;
every :attr:`RerunSink.send_every_s` of wall time (:data:`SEND_EVERY_S`) it
turns the buffer into arrays and sends one ``send_columns`` call per entity,
then flushes, so a run that is killed leaves a readable recording up to its
last flush. The same data can go to a running viewer as the run goes
(``run --connect`` / ``--spawn``).
"""

from __future__ import annotations

import importlib.metadata
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np
import pyarrow as pa  # type: ignore[import-untyped]
import rerun as rr
import rerun.blueprint as rrb

from sumoshield import inputs
from sumoshield.record import paths as P
from sumoshield.record.live import spawn_viewer
from sumoshield.record.scene import (
    STRIP_POINTS,
    Scene,
    frame,
    lane_point,
    oriented_boxes,
    scene_of,
)
from sumoshield.record.view import RecordingError
from sumoshield.runtime.agent import LABELS
from sumoshield.sim.scenario import RoadUserKind, Scenario

if TYPE_CHECKING:
    from sumoshield.abstraction.binding import BoundShield
    from sumoshield.abstraction.world import World
    from sumoshield.runtime.loop import RunConfig, RunResult, StepRecord
    from sumoshield.sim.snapshot import CollisionRecord

APPLICATION_ID: Final = "sumoshield"

FLUSH_EVERY: Final = 1000
"""At most this many decision steps buffered between two sends (memory bound)."""

SEND_EVERY_S: Final = 1.0
"""Wall time between two sends to a file.

Every send costs about fifteen ``send_columns`` calls (~0.4 ms each, mostly
rerun's own chunk handling, whatever their size) and a flush that waits for the
file (~6 ms). Paced by wall time, not by steps, a typical run (well under a
second) is sent once, at its end: sending every 50 steps made a recorded run
1.6x an unrecorded one. A long run is sent and flushed every second, so a killed
run still leaves a readable recording, losing at most its last second."""

LIVE_SEND_EVERY_S: Final = 0.2
"""Wall time between two sends to a viewer (``--connect``, ``--spawn``)."""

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

ZONE_LABELS_MIN_SCALE: Final = 0.6
"""The least map scale at which the zone labels are shown (smaller: they would overlap)."""

EGO_LABEL_OFFSET_M: Final = 3.5
"""How far to the side of the ego's box (on screen, to its right) its label sits."""


def recording_path(arg: str, config: RunConfig) -> Path:
    """Where ``--record`` writes: the given path, or a name under ``runs/``.

    The default name says scenario, delay and seed (and unshielded / full state
    when they apply), e.g. ``runs/intersection-delay2-seed0.rrd``.
    """
    if arg:
        return Path(arg)
    sc = config.scenario
    name = f"{sc.name}-delay{sc.delay_steps}-seed{sc.seed}"
    if not config.shielded:
        name += "-unshielded"
    elif (budget := config.budget).unsound:
        name += f"-unsound-shield{budget.bound}"
    if config.info_model.value != "ego-exact":
        name += f"-{config.info_model.value}"
    return Path("runs") / f"{name}.rrd"


MAP_HALF_EXTENT_M: Final = 45.0
"""Half the side of the map view: the zones and the last ~40 m of every approach."""

CAMERA_MARGIN_M: Final = 12.0
"""How far inside the map view's edge the camera keeps the ego and the nearest zone."""

FOCUS_LEAD_S: Final = 3.0
"""How long before the first intervention the recording's loop starts."""

FOCUS_TAIL_S: Final = 3.0
"""How long after the first intervention's end the loop ends."""


@dataclass(frozen=True, slots=True)
class Focus:
    """Where a recording opens: a span of simulation time, in seconds.

    The rerun blueprint has no field for the time cursor (rerun's "Control the
    viewer" guide: "The time panel blueprint has no field for the position of
    the time cursor"), so the blueprint selects this span on the ``sim_time``
    timeline and plays it in a loop: the viewer opens inside it (at the first
    intervention) whatever the cursor's start.
    """

    start_s: float
    end_s: float

    @classmethod
    def around(cls, start_s: float, end_s: float) -> Focus:
        """The span of an intervention with :data:`FOCUS_LEAD_S` / :data:`FOCUS_TAIL_S` around."""
        return cls(max(0.0, start_s - FOCUS_LEAD_S), end_s + FOCUS_TAIL_S)


def _ns(seconds: float) -> int:
    return round(seconds * 1e9)


def _plot(name: str, origin: str, y_range: tuple[float, float] | None = None) -> rrb.TimeSeriesView:
    # The legend names each series (SeriesLines names), in the corner where the
    # lines start least often.
    return rrb.TimeSeriesView(
        name=name,
        origin=origin,
        plot_legend=rrb.PlotLegend(rrb.Corner2D.RightTop, visible=True),
        axis_y=None if y_range is None else rrb.ScalarAxis(range=y_range, zoom_lock=False),
    )


def _time_panel(focus: Focus | None) -> rrb.TimePanel:
    if focus is None:
        return rrb.TimePanel(state="collapsed", timeline=P.SIM_TIME)
    return rrb.TimePanel(
        state="collapsed",
        timeline=P.SIM_TIME,
        play_state="playing",
        loop_mode="selection",
        time_selection=rrb.components.AbsoluteTimeRange(_ns(focus.start_s), _ns(focus.end_s)),
    )


def blueprint(
    half_extent_m: float = MAP_HALF_EXTENT_M, focus: Focus | None = None
) -> rrb.Blueprint:
    """The default layout: map, time series and event log side by side.

    The map view shows the root frame, in which the ``map`` entity is moved and
    scaled by the camera (:func:`~sumoshield.record.scene.frame`): the view
    stays put and holds the ego and the nearest junction's zones, from the
    ego's departure ~250 m out to past the zones. Every plot's time axis is
    ``sim_time`` (seconds); with a ``focus`` (the first intervention), the
    time panel loops over it.
    """
    h = half_extent_m
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(
                name="Map (holds the ego and the nearest conflict zones)",
                origin="/",
                contents=f"/{P.MAP}/**",
                visual_bounds=rrb.VisualBounds2D(x_range=[-h, h], y_range=[-h, h]),
                background=(30, 34, 30),
            ),
            rrb.Vertical(
                _plot("Ego speed [m/s]", P.PLOT_SPEED),
                _plot("Ego acceleration [m/s²]", P.PLOT_ACCEL),
                _plot("Distance [m]", P.PLOT_DISTANCE),
                _plot(
                    "Actions: 2 A(ccelerate), 1 S(tay), 0 D(ecelerate), −1 emergency",
                    P.SHIELD_ACTIONS,
                    (-1.3, 2.3),
                ),
                _plot("Shield verdict", P.SHIELD_VERDICT, (-0.3, 3.3)),
                _plot("Candidate scores", P.PLOT_SCORES),
                _plot("Shield decision time [µs]", P.PLOT_DECIDE),
            ),
            rrb.Vertical(
                rrb.TextLogView(
                    name="Events",
                    origin=P.EVENTS,
                    columns=rrb.archetypes.TextLogColumns(
                        timeline_columns=[rrb.encodings.TimelineColumn(P.SIM_TIME)],
                        text_log_columns=[
                            rrb.encodings.TextLogColumn("LogLevel"),
                            rrb.encodings.TextLogColumn("Body"),
                            rrb.encodings.TextLogColumn("EntityPath", visible=False),
                        ],
                    ),
                ),
                rrb.TextDocumentView(name="Decision", origin=P.DECISION),
                row_shares=[3, 2],
            ),
            column_shares=[5, 4, 4],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        _time_panel(focus),
    )


def _strips(points: np.ndarray) -> Any:
    """Equal-length polylines ``(n, k, 2)`` as rerun's LineStrip2D arrow array.

    Built directly: rerun's own conversion walks the strips one by one in Python.
    """
    n, k = points.shape[0], points.shape[1] if points.ndim == 3 else 0
    dtype = rr.components.LineStrip2DBatch._ARROW_DATATYPE
    assert dtype is not None
    flat = pa.array(np.ascontiguousarray(points, dtype=np.float32).reshape(-1))
    inner = pa.FixedSizeListArray.from_arrays(flat, type=dtype.value_type)
    offsets = pa.array(np.arange(0, n * k + 1, max(k, 1), dtype=np.int32)[: n + 1])
    return pa.ListArray.from_arrays(offsets, inner, type=dtype)


SERIES: Final = {
    P.SPEED_EGO: ("ego speed", GREEN),
    P.ACCEL_EGO: ("ego acceleration", GREEN),
    P.DIST_EGO_ZONE: ("ego to next zone", GREEN),
    P.DIST_NEAREST: ("ego to nearest road user", BLUE),
    P.DECIDE_US: ("shield decision time", BLUE),
}
"""Name and colour of each single time series (the plot legends show the names)."""

MULTI_SERIES: Final = {
    # A wide line under a thin one: where the two are equal both stay visible.
    P.SHIELD_ACTIONS: (["proposed by the agent", "applied"], [BLUE, ORANGE], [6.0, 2.0]),
    P.SHIELD_VERDICT: (
        ["allowed actions (count)", "intervened (1 = yes)"],
        [GREEN, RED],
        [6.0, 2.0],
    ),
    P.PLOT_SCORES: (
        [f"score {label}" for label in LABELS],
        [RED, BLUE, GREEN][: len(LABELS)],
        [2.0] * len(LABELS),
    ),
}
"""Names, colours and widths of the series of each multi-series plot, in column order."""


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
    change = f" · {_action_text(s.proposed)}→{_action_text(s.applied)}" if intervened else ""
    return f"ego {speed_mps:.1f} m/s{where}{change}"


def _plural(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _span_text(steps: int, seconds: float) -> str:
    return f"{seconds:.1f} s ({_plural(steps, 'step')})"


def _allowed_text(mask: int) -> str:
    names = [label for i, label in enumerate(LABELS) if mask >> i & 1]
    return "{" + ", ".join(names) + "}" if names else "∅"


def _action_text(a: int) -> str:
    return LABELS[a] if a >= 0 else "emergency brake"


@dataclass
class _Events:
    """Text events of one flush: (step, time, entity, level, text)."""

    rows: list[tuple[int, float, str, str, str]] = field(default_factory=list)

    def add(self, step: int, time_s: float, entity: str, level: str, text: str) -> None:
        self.rows.append((step, time_s, entity, level, text))


class RerunSink:
    """A :class:`~sumoshield.runtime.loop.Sink` that writes a rerun recording.

    The same data go to a file, to a running viewer (``connect``), to a viewer
    this sink starts (``spawn``), or to several of them at once.

    Args:
        path: The ``.rrd`` file to write (its folder is created), or None.
        flush_every: At most this many steps buffered between two sends.
        send_every_s: Wall time between two sends (and flushes); default
            :data:`SEND_EVERY_S`, or :data:`LIVE_SEND_EVERY_S` when streaming.
        connect: A viewer's gRPC URL to stream to (``rerun+http://HOST:PORT/proxy``).
        spawn: Start a native viewer (if none listens on its port) and stream to it.
    """

    def __init__(
        self,
        path: Path | None,
        flush_every: int = FLUSH_EVERY,
        *,
        send_every_s: float | None = None,
        connect: str | None = None,
        spawn: bool = False,
    ) -> None:
        if path is None and connect is None and not spawn:
            raise RecordingError("A recording needs a file, a viewer to connect to, or --spawn.")
        self.path = None if path is None else Path(path)
        self.connect = connect
        self.spawn = spawn
        self.flush_every = flush_every
        live = connect is not None or spawn
        self.send_every_s = (
            send_every_s
            if send_every_s is not None
            else (LIVE_SEND_EVERY_S if live else SEND_EVERY_S)
        )
        self._last_send = 0.0
        self._rec: rr.RecordingStream | None = None
        self._buffer: list[StepRecord] = []
        self._scene: Scene | None = None
        self._scenario: Scenario | None = None
        self._step_length_s = 0.1
        self._intervening_since: int | None = None
        self._intervening_since_s = 0.0
        self._first_intervention: tuple[float, float | None] | None = None
        self._intervention_steps = 0
        self._last: tuple[int, float] = (0, 0.0)
        self._index_values: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))
        self._pairs: set[frozenset[str]] = set()
        self._collision_points: list[tuple[float, float]] = []
        self._collision_labels: list[str] = []

    # -- Sink protocol -----------------------------------------------------

    def start(
        self,
        config: RunConfig,
        meta: dict[str, Any],
        shield: BoundShield | None = None,
        world: World | None = None,
    ) -> None:
        """Open the file, send the blueprint, metadata and the static map (drawn
        from the run's world)."""
        sc = config.scenario
        self._scenario = sc
        geometry = None if world is None else world.geometry
        self._scene = scene_of(sc, _shield_top_speeds(shield), geometry)
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=None)
        rec.set_sinks(*self._sinks(), default_blueprint=blueprint())
        self._rec = rec
        state = "shielded" if config.shielded else "unshielded"
        if shield is not None and shield.budget.unsound:
            budget = shield.budget
            state = f"UNSOUND: injected delay {budget.injected} > shield bound {budget.bound}"
        rec.send_recording_name(f"{sc.name} · delay {sc.delay_steps} · seed {sc.seed} · {state}")
        props = {k: v for k, v in meta.items() if v is not None}
        props.update(
            sumo_version=_sumo_version(),
            delay_mode=sc.delay_mode.value,
            step_length_s=sc.step_length_s,
            decision_period_s=sc.decision_period_s,
            duration_s=sc.duration_s,
        )
        rec.send_property("run", rr.AnyValues(**props))
        self._send_static()
        self._last_send = time.monotonic()

    def record(self, step: StepRecord) -> None:
        """Buffer one step; send the buffer every ``send_every_s`` (or ``flush_every`` steps)."""
        self._buffer.append(step)
        if (
            len(self._buffer) >= self.flush_every
            or time.monotonic() - self._last_send >= self.send_every_s
        ):
            self.flush()

    def close(self, result: RunResult) -> None:
        """Send what is buffered, end an open intervention, store the summary."""
        rec = self._require()
        events = _Events()
        self._send(self._buffer, events)
        self._buffer = []
        if self._intervening_since is not None:
            step, t = self._last
            events.add(
                step,
                t,
                P.EV_INTERVENTION,
                "INFO",
                "end (run ended): "
                + _span_text(step - self._intervening_since + 1, t - self._intervening_since_s),
            )
            self._end_intervention(t)
        self._send_events(events)
        focus = self.focus
        if focus is not None:
            # Known only now: the same layout again, opening at the first intervention.
            rec.send_blueprint(blueprint(focus=focus), make_active=True, make_default=True)
        summary = {
            k: v for k, v in result.as_json().items() if v is not None and k != "collision_records"
        }
        summary["collision_records"] = [" ".join(map(str, r)) for r in result.collision_records]
        rec.send_property("result", rr.AnyValues(**summary))
        self._flush_stream(rec)
        rec.disconnect()
        self._rec = None

    @property
    def focus(self) -> Focus | None:
        """Where the recording opens: around its first intervention (None: there is none)."""
        if self._first_intervention is None:
            return None
        start, end = self._first_intervention
        return Focus.around(start, start if end is None else end)

    def _end_intervention(self, t: float) -> None:
        if self._first_intervention is not None and self._first_intervention[1] is None:
            self._first_intervention = (self._first_intervention[0], t)
        self._intervening_since = None

    # -- sending -------------------------------------------------------------

    def flush(self) -> None:
        """Send the buffered steps and flush the file."""
        rec = self._require()
        events = _Events()
        self._send(self._buffer, events)
        self._send_events(events)
        self._buffer = []
        self._flush_stream(rec)
        self._last_send = time.monotonic()

    def _flush_stream(self, rec: rr.RecordingStream) -> None:
        """Flush to every sink; a viewer that went away is one line, not a traceback."""
        try:
            rec.flush()
        except RuntimeError as exc:  # rerun's gRPC sink: "unable to connect for 7s"
            raise RecordingError(
                f"The rerun viewer at {self.connect or '127.0.0.1 (--spawn)'} stopped taking "
                f"the recording ({inputs.one_line(str(exc))}); keep it open for the whole run, "
                "or use --record PATH.rrd."
            ) from None

    def _sinks(self) -> list[Any]:
        sinks: list[Any] = []
        if self.path is not None:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise RecordingError(
                    f"Cannot create the folder of recording {self.path}: {exc}."
                ) from None
            sinks.append(rr.FileSink(self.path))
        if self.spawn:
            # A native viewer on rerun's default port (or the one already there).
            spawn_viewer()  # a viewer that did not start: one line, not a traceback
            sinks.append(rr.GrpcSink())  # rerun's default address: that viewer
        if self.connect is not None:
            sinks.append(rr.GrpcSink(self.connect))
        return sinks

    def _require(self) -> rr.RecordingStream:
        if self._rec is None:
            raise RecordingError(
                f"Recording {self.path or self.connect or 'to a spawned viewer'} is not open "
                "(start() not called, or closed)."
            )
        return self._rec

    def _send_static(self) -> None:
        rec = self._require()
        assert self._scene is not None
        m = self._scene.static_map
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
                rr.LineStrips2D(
                    m.crossings, radii=m.crossing_radii_m, colors=CROSSING, draw_order=3.0
                ),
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
        rec.log(
            P.MAP_EGO_LABEL,
            rr.Points2D.from_fields(
                colors=LABEL_TEXT, radii=0.05, show_labels=True, draw_order=30.0
            ),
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
        kinds = {f.kind for f in self._scenario.flows} if self._scenario is not None else set()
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
        for path, (name, color) in SERIES.items():
            rec.log(path, rr.SeriesLines(names=name, colors=color), static=True)
        for path, (names, cols, widths) in MULTI_SERIES.items():
            rec.log(path, rr.SeriesLines(names=names, colors=cols, widths=widths), static=True)

    def _send(self, buf: list[StepRecord], events: _Events) -> None:
        if not buf:
            return
        rec = self._require()
        scene = self._scene
        assert scene is not None and self._scenario is not None
        steps = np.array([s.step for s in buf], dtype=np.int64)
        times = np.array([s.time_s for s in buf], dtype=np.float64)
        index = [rr.TimeColumn(P.STEP, sequence=steps), rr.TimeColumn(P.SIM_TIME, duration=times)]
        self._last = (int(steps[-1]), float(times[-1]))
        self._index_values = (steps, times)

        # The ego: an oriented box coloured by the decision.
        egos = [s.snapshot.ego for s in buf]
        ex = np.array([e.x_m for e in egos])
        ey = np.array([e.y_m for e in egos])
        speed = np.array([e.speed_mps for e in egos])
        dist = np.array([e.dist_to_zone_m for e in egos])
        n = len(buf)
        ego_w = np.full(n, self._scenario.ego.width_m)
        boxes = oriented_boxes(
            ex,
            ey,
            np.array([e.angle_deg for e in egos]),
            np.array([e.length_m for e in egos]),
            ego_w,
            np.ones(n),
        )
        intervened = np.array([s.verdict is not None and s.verdict.intervened for s in buf])
        applied = np.array([s.applied for s in buf], dtype=np.int64)
        colors = np.where(
            (applied < 0)[:, None],
            np.array(RED),
            np.where(intervened[:, None], np.array(ORANGE), np.array(GREEN)),
        ).astype(np.uint8)
        rec.send_columns(
            P.MAP_EGO,
            indexes=index,
            columns=rr.LineStrips2D.columns(
                strips=_strips(boxes), colors=colors, radii=np.full(n, 0.2)
            ),
        )
        # The camera: the whole map moves (and zooms out) so that the ego and
        # the nearest junction stay in the view.
        m = scene.static_map
        ego_xy = np.column_stack([ex, -ey])
        look, scale = frame(ego_xy, m.junction_centres, MAP_HALF_EXTENT_M, CAMERA_MARGIN_M)
        rec.send_columns(
            P.MAP,
            indexes=index,
            columns=rr.Transform3D.columns(
                translation=np.column_stack([-look * scale[:, None], np.zeros(n)]).astype(
                    np.float32
                ),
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
        # The label beside the box (a fixed distance on screen), in dark text.
        next_zone = scene.next_zone_m(dist)
        labels = [_ego_label(v, z, s) for v, z, s in zip(speed, next_zone, buf, strict=True)]
        beside = ego_xy + np.array([EGO_LABEL_OFFSET_M, 0.0]) / scale[:, None]
        rec.send_columns(
            P.MAP_EGO_LABEL,
            indexes=index,
            columns=rr.Points2D.columns(positions=beside.astype(np.float32), labels=labels),
        )

        # Other road users: true bodies, ghosts (delayed observations), forward sets.
        others_bodies = self._bodies([s.snapshot.others for s in buf])
        self._send_others(buf, index, others_bodies)

        # Time series.
        others_dist = _nearest(others_bodies, ex, ey)
        self._scalars(P.SPEED_EGO, index, speed)
        self._scalars(P.ACCEL_EGO, index, np.array([s.acceleration_mps2 for s in buf]))
        self._scalars(P.DIST_EGO_ZONE, index, next_zone)
        self._scalars(P.DIST_NEAREST, index, others_dist)
        proposed = np.array([s.proposed for s in buf], dtype=np.float64)
        self._scalars(P.SHIELD_ACTIONS, index, np.column_stack([proposed, applied]))
        shielded = np.array([s.verdict is not None for s in buf])
        allowed = np.array([0 if s.verdict is None else s.verdict.allowed.bit_count() for s in buf])
        verdict = np.column_stack([allowed, intervened]).astype(np.float64)
        self._scalars(P.SHIELD_VERDICT, index, np.where(shielded[:, None], verdict, np.nan))
        self._scalars(
            P.DECIDE_US,
            index,
            np.array([np.nan if s.verdict is None else s.verdict.decide_ns / 1e3 for s in buf]),
        )
        nan_scores = [math.nan] * len(LABELS)
        scores = np.array(
            [
                s.verdict.scores
                if s.verdict is not None and s.verdict.scores is not None
                else nan_scores
                for s in buf
            ],
            dtype=np.float64,
        )
        self._scalars(P.PLOT_SCORES, index, np.where(np.isinf(scores), np.nan, scores))

        # The decision as a document, and the text events.
        rec.send_columns(
            P.DECISION,
            indexes=index,
            columns=rr.TextDocument.columns(
                text=[
                    self._decision_text(s, float(z)) for s, z in zip(buf, next_zone, strict=True)
                ],
                media_type=["text/markdown"] * n,
            ),
        )
        for s in buf:
            self._step_events(s, events)

    def _send_others(
        self, buf: list[StepRecord], index: list[rr.TimeColumn], others: _Bodies
    ) -> None:
        """True bodies, ghosts and forward sets of every step of ``buf``, vectorised."""
        rec = self._require()
        scene = self._scene
        assert scene is not None and self._scenario is not None
        rec.send_columns(P.MAP_OTHERS, indexes=index, columns=_boxes_columns(others))
        views = [s.view or () for s in buf]
        ghosts = self._bodies([tuple(o.user for o in view) for view in views])
        rec.send_columns(P.MAP_GHOSTS, indexes=index, columns=_boxes_columns(ghosts))

        # Forward sets: vehicles along their path from the ghost's rear to its front
        # plus the largest travel since, pedestrians a disc around the ghost.
        period = self._scenario.decision_period_s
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
            strips = np.zeros((int(on_path.sum()), STRIP_POINTS, 2), dtype=np.float32)
            radii = np.zeros(len(strips), dtype=np.float32)
            sub = stream[on_path]
            for stream_id, path in scene.streams.items():
                rows = sub == stream_id
                if not rows.any():
                    continue
                sel = np.flatnonzero(on_path)[rows]
                front = path.zone_entry_m - dist[sel]
                strips[rows] = path.strips(front - length[sel], front + reach[sel])
                radii[rows] = path.radius_m
            counts = np.bincount(step_of[on_path], minlength=len(buf))
            rec.send_columns(
                P.MAP_FORWARD_VEHICLES,
                indexes=index,
                columns=rr.LineStrips2D.columns(strips=_strips(strips), radii=radii).partition(
                    counts
                ),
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

    def _bodies(self, per_step: list[tuple[Any, ...]]) -> _Bodies:
        """Many road users over many steps as one array (one Python pass over them)."""
        scene = self._scene
        assert scene is not None
        widths = scene.widths_m
        vehicle = RoadUserKind.VEHICLE
        counts = np.fromiter((len(users) for users in per_step), np.int64, len(per_step))
        rows = [
            (
                u.x_m,
                u.y_m,
                u.angle_deg,
                u.length_m,
                widths.get(u.stream_id, u.length_m),
                u.kind is vehicle,
            )
            for users in per_step
            for u in users
        ]
        values = np.array(rows, dtype=np.float64).reshape(-1, 6)
        return _Bodies(values, counts)

    def _scalars(self, path: str, index: list[rr.TimeColumn], values: np.ndarray) -> None:
        """A time series column (one or several series); steps with a NaN are left out."""
        keep = ~np.isnan(values) if values.ndim == 1 else ~np.isnan(values).any(axis=1)
        if not keep.any():
            return
        if not keep.all():
            steps, times = self._index_values
            index = [
                rr.TimeColumn(P.STEP, sequence=steps[keep]),
                rr.TimeColumn(P.SIM_TIME, duration=times[keep]),
            ]
        self._require().send_columns(
            path, indexes=index, columns=rr.Scalars.columns(scalars=values[keep])
        )

    def _decision_text(self, s: StepRecord, gap: float) -> str:
        """The decision of a step; ``gap``: the ego's distance to its next zone (NaN: none)."""
        ego = s.snapshot.ego
        where = (
            "past its last zone"
            if math.isnan(gap)
            else "in a conflict zone"
            if gap == 0
            else f"{gap:.1f} m to its next conflict zone"
        )
        head = (
            f"**step {s.step}**, t = {s.time_s:.1f} s — ego {ego.speed_mps:.1f} m/s, "
            f"{where}, {_plural(len(s.snapshot.others), 'road user')}\n\n"
        )
        v = s.verdict
        if v is None:
            return head + f"unshielded: the agent applies **{_action_text(s.applied)}**"
        verdict = "**intervened**" if v.intervened else "kept"
        text = (
            head
            + f"proposed **{_action_text(s.proposed)}** → "
            + f"applied **{_action_text(s.applied)}** ({verdict})\n\n"
            + f"allowed {_allowed_text(v.allowed)}"
        )
        if v.scores is not None:
            text += "\n\nscores (min forward-set mean): " + ", ".join(
                f"{label} {score:.3f}" for label, score in zip(LABELS, v.scores, strict=False)
            )
        if v.stale:
            text += f"\n\n{v.stale} stale observations"
        return text + f"\n\ndecided in {v.decide_ns / 1e3:.0f} µs"

    def _step_events(self, s: StepRecord, events: _Events) -> None:
        v = s.verdict
        t = s.time_s
        if v is not None:
            if v.intervened and self._intervening_since is None:
                self._intervening_since = s.step
                self._intervening_since_s = t
                if self._first_intervention is None:
                    self._first_intervention = (t, None)
                events.add(
                    s.step,
                    t,
                    P.EV_INTERVENTION,
                    "WARN",
                    f"intervention: {_action_text(s.proposed)} → {_action_text(s.applied)}, "
                    f"allowed {_allowed_text(v.allowed)}",
                )
            elif not v.intervened and self._intervening_since is not None:
                events.add(
                    s.step,
                    t,
                    P.EV_INTERVENTION,
                    "INFO",
                    "end: "
                    + _span_text(s.step - self._intervening_since, t - self._intervening_since_s),
                )
                self._end_intervention(t)
            if v.empty:
                events.add(
                    s.step,
                    t,
                    P.EV_EMPTY,
                    "ERROR",
                    f"empty allowed set: emergency brake ({s.acceleration_mps2:.1f} m/s²)",
                )
            if v.stale:
                events.add(s.step, t, P.EV_STALE, "WARN", f"stale: {_plural(v.stale, 'road user')}")
        for c in s.collisions:
            if c.pair in self._pairs:
                continue
            self._pairs.add(c.pair)
            events.add(s.step, t, P.EV_COLLISION, "CRITICAL", _collision_text(c))
            assert self._scenario is not None
            point = lane_point(self._scenario, c.lane_id, c.pos_m)
            if point is None:
                point = (s.snapshot.ego.x_m, -s.snapshot.ego.y_m)
            self._collision_points.append(point)
            self._collision_labels.append(f"{c.collider} / {c.victim}")
            self._require().send_columns(
                P.MAP_COLLISIONS,
                indexes=[
                    rr.TimeColumn(P.STEP, sequence=[s.step]),
                    rr.TimeColumn(P.SIM_TIME, duration=[t]),
                ],
                columns=rr.Points2D.columns(
                    positions=np.array(self._collision_points),
                    labels=self._collision_labels,
                    colors=[RED] * len(self._collision_points),
                    radii=[1.5] * len(self._collision_points),
                ).partition([len(self._collision_points)]),
            )

    def _send_events(self, events: _Events) -> None:
        rec = self._require()
        by_entity: dict[str, list[tuple[int, float, str, str, str]]] = {}
        for row in events.rows:
            by_entity.setdefault(row[2], []).append(row)
        for entity, rows in by_entity.items():
            rec.send_columns(
                entity,
                indexes=[
                    rr.TimeColumn(P.STEP, sequence=[r[0] for r in rows]),
                    rr.TimeColumn(P.SIM_TIME, duration=[r[1] for r in rows]),
                ],
                columns=rr.TextLog.columns(text=[r[4] for r in rows], level=[r[3] for r in rows]),
            )


@dataclass(frozen=True, slots=True)
class _Bodies:
    """Road users of consecutive steps: ``values`` columns x, y, heading, length,
    width, is-vehicle (one row per user), ``counts`` users per step."""

    values: np.ndarray
    counts: np.ndarray


def _boxes_columns(bodies: _Bodies) -> rr.ComponentColumnList:
    """Oriented-box strips of many road users over many steps, partitioned per step."""
    v = bodies.values
    if not len(v):
        empty = np.zeros((0, 5, 2), dtype=np.float32)
        return rr.LineStrips2D.columns(strips=_strips(empty)).partition(bodies.counts)
    boxes = oriented_boxes(v[:, 0], v[:, 1], v[:, 2], v[:, 3], v[:, 4], v[:, 5])
    return rr.LineStrips2D.columns(strips=_strips(boxes)).partition(bodies.counts)


def _nearest(others: _Bodies, ex: np.ndarray, ey: np.ndarray) -> np.ndarray:
    """Per step, the distance from the ego to the nearest other road user (NaN: none)."""
    counts = others.counts
    out = np.full(len(counts), np.nan)
    if not len(others.values):
        return out
    ox, oy = others.values[:, 0], others.values[:, 1]
    d = np.hypot(ox - np.repeat(ex, counts), oy - np.repeat(ey, counts))
    seen = counts > 0
    # Empty steps have no elements, so each start's segment is that step's users.
    starts = (np.cumsum(counts) - counts)[seen]
    out[seen] = np.minimum.reduceat(d, starts)
    return out


def _collision_text(c: CollisionRecord) -> str:
    who = "the ego" if "ego" in c.pair else "two road users"
    return (
        f"collision ({who}): {c.collider} hit {c.victim}, SUMO type {c.kind!r}, lane {c.lane_id} "
        f"at {c.pos_m:.1f} m, t = {c.time_s:.1f} s"
    )


def _sumo_version() -> str:
    for dist in ("libsumo", "eclipse-sumo", "sumolib"):
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            continue
    return "unknown"


def _shield_top_speeds(shield: BoundShield | None) -> tuple[tuple[RoadUserKind, float], ...]:
    """The shield's top speed per kind (its game's axes), for the forward sets.

    Unshielded runs fall back to the flows' own top speeds.
    """
    if shield is None:
        return ()
    out = []
    for ks in shield.kinds:
        axis = ks.params.vehicle if ks.params.vehicle is not None else ks.params.pedestrian
        if axis is not None:
            out.append((ks.kind, float(axis.max_speed_mps)))
    return tuple(sorted(out, key=lambda kv: kv[0].value))
