"""The rerun sink: a run's steps, buffered and sent in columns to a file or a viewer.

Per step the sink only keeps the :class:`~sumoshield.runtime.loop.StepRecord`;
every :attr:`RerunSink.send_every_s` of wall time (:data:`SEND_EVERY_S`) it
turns the buffer into arrays and sends one ``send_columns`` call per entity,
then flushes, so a run that is killed leaves a readable recording up to its
last flush. The same data can go to a running viewer as the run goes
(``run --connect`` / ``--spawn``).

The sink coordinates; what it draws lives by concern: the static scene
(:mod:`~sumoshield.record.static`), the per-step entities
(:mod:`~sumoshield.record.entities`), the time series
(:mod:`~sumoshield.record.series`), the decisions and events
(:mod:`~sumoshield.record.events`) and the blueprint
(:mod:`~sumoshield.record.layout`), each drawing from the same columns
(:class:`~sumoshield.record.columns.Batch`).
"""

from __future__ import annotations

import importlib.metadata
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import rerun as rr

from sumoshield import inputs
from sumoshield.record import entities, series, static
from sumoshield.record.columns import Batch
from sumoshield.record.events import EventLog, Events, send_decisions
from sumoshield.record.layout import FOCUS_LEAD_S, FOCUS_TAIL_S, Focus, blueprint
from sumoshield.record.live import spawn_viewer
from sumoshield.record.scene import Scene, scene_of
from sumoshield.record.view import RecordingError
from sumoshield.sim.scenario import RoadUserKind

if TYPE_CHECKING:
    from sumoshield.abstraction.binding import BoundShield
    from sumoshield.abstraction.world import World
    from sumoshield.runtime.loop import RunConfig, RunResult, StepRecord

__all__ = [
    "APPLICATION_ID",
    "FLUSH_EVERY",
    "FOCUS_LEAD_S",
    "FOCUS_TAIL_S",
    "LIVE_SEND_EVERY_S",
    "SEND_EVERY_S",
    "Focus",
    "RerunSink",
    "blueprint",
    "recording_path",
]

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
        self._events: EventLog | None = None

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
        self._events = EventLog(sc)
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
        static.send_scene(rec, self._scene.static_map)
        entities.send_styles(rec, {f.kind for f in sc.flows})
        series.send_styles(rec)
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
        events = Events()
        self._send(self._buffer, events)
        self._buffer = []
        self._event_log().run_ended(events)
        events.send(rec)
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
        return None if self._events is None else self._events.focus

    # -- sending -------------------------------------------------------------

    def flush(self) -> None:
        """Send the buffered steps and flush the file."""
        rec = self._require()
        events = Events()
        self._send(self._buffer, events)
        events.send(rec)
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

    def _event_log(self) -> EventLog:
        if self._events is None:
            raise RecordingError("A recording's events start with start().")
        return self._events

    def _send(self, buf: list[StepRecord], events: Events) -> None:
        """Send the buffered steps: entities, series, decisions; collect their events."""
        if not buf:
            return
        rec = self._require()
        scene = self._scene
        assert scene is not None
        scenario = self._event_log().scenario
        batch = Batch.of(buf, scene)
        entities.send_entities(rec, batch, scene, scenario)
        series.send_series(rec, batch)
        send_decisions(rec, batch)
        self._event_log().steps(rec, batch, events)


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
