"""What the shield decided and what happened: the decision document, the text events, collisions.

:class:`EventLog` follows a run step by step (an intervention's start and end,
empty allowed sets, stale observations, each colliding pair once) and keeps
the first intervention, where the recording opens
(:class:`~sumoshield.record.layout.Focus`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from sumoshield.games.longitudinal import TRAFFIC_LABELS
from sumoshield.record import paths as P
from sumoshield.record.columns import Batch
from sumoshield.record.layout import Focus
from sumoshield.record.scene import lane_point
from sumoshield.record.style import RED
from sumoshield.sim.ids import EGO_ID

if TYPE_CHECKING:
    from sumoshield.runtime.loop import StepRecord
    from sumoshield.sim.scenario import Scenario
    from sumoshield.sim.snapshot import CollisionRecord


def plural(n: int, noun: str) -> str:
    """``1 step``, ``2 steps``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def span_text(steps: int, seconds: float) -> str:
    """A span of time, in seconds and in steps."""
    return f"{seconds:.1f} s ({plural(steps, 'step')})"


def allowed_text(mask: int) -> str:
    """An allowed-action bit mask as a set of labels (∅: empty)."""
    names = [label for i, label in enumerate(TRAFFIC_LABELS) if mask >> i & 1]
    return "{" + ", ".join(names) + "}" if names else "∅"


def action_text(a: int) -> str:
    """An action's label (negative: the emergency brake)."""
    return TRAFFIC_LABELS[a] if a >= 0 else "emergency brake"


def collision_text(c: CollisionRecord) -> str:
    """One line for a collision SUMO reported."""
    who = "the ego" if EGO_ID in c.pair else "two road users"
    return (
        f"collision ({who}): {c.collider} hit {c.victim}, SUMO type {c.kind!r}, lane {c.lane_id} "
        f"at {c.pos_m:.1f} m, t = {c.time_s:.1f} s"
    )


def decision_text(s: StepRecord, gap: float) -> str:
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
        f"{where}, {plural(len(s.snapshot.others), 'road user')}\n\n"
    )
    v = s.verdict
    if v is None:
        return head + f"unshielded: the agent applies **{action_text(s.applied)}**"
    verdict = "**intervened**" if v.intervened else "kept"
    text = (
        head
        + f"proposed **{action_text(s.proposed)}** → "
        + f"applied **{action_text(s.applied)}** ({verdict})\n\n"
        + f"allowed {allowed_text(v.allowed)}"
    )
    if v.scores is not None:
        text += "\n\nscores (min forward-set mean): " + ", ".join(
            f"{label} {score:.3f}" for label, score in zip(TRAFFIC_LABELS, v.scores, strict=False)
        )
    if v.stale:
        text += f"\n\n{v.stale} stale observations"
    return text + f"\n\ndecided in {v.decide_ns / 1e3:.0f} µs"


def send_decisions(rec: rr.RecordingStream, batch: Batch) -> None:
    """The decision of every step of ``batch``, as a markdown document."""
    rec.send_columns(
        P.DECISION,
        indexes=batch.index(),
        columns=rr.TextDocument.columns(
            text=[
                decision_text(s, float(z))
                for s, z in zip(batch.records, batch.next_zone_m, strict=True)
            ],
            media_type=["text/markdown"] * len(batch),
        ),
    )


@dataclass
class Events:
    """Text events of one flush: (step, time, entity, level, text)."""

    rows: list[tuple[int, float, str, str, str]] = field(default_factory=list)

    def add(self, step: int, time_s: float, entity: str, level: str, text: str) -> None:
        self.rows.append((step, time_s, entity, level, text))

    def send(self, rec: rr.RecordingStream) -> None:
        """One text-log column per event entity."""
        by_entity: dict[str, list[tuple[int, float, str, str, str]]] = {}
        for row in self.rows:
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


class EventLog:
    """A run's events as it goes: interventions, empty allowed sets, stale
    observations and collisions (each colliding pair once, drawn on the map).

    Args:
        scenario: The run's scenario (where a collision's lane lies).
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self._intervening_since: int | None = None
        self._intervening_since_s = 0.0
        self._first_intervention: tuple[float, float | None] | None = None
        self._last: tuple[int, float] = (0, 0.0)
        self._pairs: set[frozenset[str]] = set()
        self._collision_points: list[tuple[float, float]] = []
        self._collision_labels: list[str] = []

    @property
    def focus(self) -> Focus | None:
        """Where the recording opens: around its first intervention (None: there is none)."""
        if self._first_intervention is None:
            return None
        start, end = self._first_intervention
        return Focus.around(start, start if end is None else end)

    def steps(self, rec: rr.RecordingStream, batch: Batch, events: Events) -> None:
        """The events of every step of ``batch``, in order."""
        self._last = (int(batch.step[-1]), float(batch.time_s[-1]))
        for s in batch.records:
            self._step(rec, s, events)

    def run_ended(self, events: Events) -> None:
        """End an intervention still open when the run ends."""
        if self._intervening_since is None:
            return
        step, t = self._last
        events.add(
            step,
            t,
            P.EV_INTERVENTION,
            "INFO",
            "end (run ended): "
            + span_text(step - self._intervening_since + 1, t - self._intervening_since_s),
        )
        self._end_intervention(t)

    def _end_intervention(self, t: float) -> None:
        if self._first_intervention is not None and self._first_intervention[1] is None:
            self._first_intervention = (self._first_intervention[0], t)
        self._intervening_since = None

    def _step(self, rec: rr.RecordingStream, s: StepRecord, events: Events) -> None:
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
                    f"intervention: {action_text(s.proposed)} → {action_text(s.applied)}, "
                    f"allowed {allowed_text(v.allowed)}",
                )
            elif not v.intervened and self._intervening_since is not None:
                events.add(
                    s.step,
                    t,
                    P.EV_INTERVENTION,
                    "INFO",
                    "end: "
                    + span_text(s.step - self._intervening_since, t - self._intervening_since_s),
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
                events.add(s.step, t, P.EV_STALE, "WARN", f"stale: {plural(v.stale, 'road user')}")
        for c in s.collisions:
            if c.pair not in self._pairs:
                self._pairs.add(c.pair)
                events.add(s.step, t, P.EV_COLLISION, "CRITICAL", collision_text(c))
                self._send_collision(rec, s, c)

    def _send_collision(self, rec: rr.RecordingStream, s: StepRecord, c: CollisionRecord) -> None:
        """Every collision point so far, at the step of the newest one."""
        point = lane_point(self.scenario, c.lane_id, c.pos_m)
        if point is None:
            point = (s.snapshot.ego.x_m, -s.snapshot.ego.y_m)
        self._collision_points.append(point)
        self._collision_labels.append(f"{c.collider} / {c.victim}")
        rec.send_columns(
            P.MAP_COLLISIONS,
            indexes=[
                rr.TimeColumn(P.STEP, sequence=[s.step]),
                rr.TimeColumn(P.SIM_TIME, duration=[s.time_s]),
            ],
            columns=rr.Points2D.columns(
                positions=np.array(self._collision_points),
                labels=self._collision_labels,
                colors=[RED] * len(self._collision_points),
                radii=[1.5] * len(self._collision_points),
            ).partition([len(self._collision_points)]),
        )
