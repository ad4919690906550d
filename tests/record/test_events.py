"""The event log of a run: interventions as spans, the focus on the first one, the texts."""

from __future__ import annotations

from typing import Any

import numpy as np

from sumoshield.record import paths as P
from sumoshield.record.events import EventLog, Events, allowed_text, decision_text, plural
from sumoshield.runtime.traffic import Verdict
from sumoshield.sim.scenario import load_scenario


class _Batch:
    """What :meth:`EventLog.steps` reads of a batch."""

    def __init__(self, records: list[Any]) -> None:
        self.records = records
        self.step = np.array([r.step for r in records])
        self.time_s = np.array([r.time_s for r in records])


class _Step:
    def __init__(self, step: int, proposed: int, action: int, allowed: int) -> None:
        self.step, self.time_s = step, 0.5 * step
        self.proposed, self.applied = proposed, action
        self.verdict = Verdict(proposed, action, allowed, None, 0, 0)
        self.collisions = ()
        self.acceleration_mps2 = -4.0


def _log(steps: list[_Step]) -> tuple[EventLog, Events]:
    log, events = EventLog(load_scenario("intersection")), Events()
    log.steps(None, _Batch(steps), events)  # type: ignore[arg-type]  # no collision: no send
    return log, events


def test_an_intervention_is_one_start_and_one_end_and_the_focus_is_the_first() -> None:
    kept, braked = (2, 2, 0b111), (2, 0, 0b001)
    log, events = _log([_Step(i, *(braked if i in (2, 3, 6) else kept)) for i in range(8)])
    rows = [(step, text) for step, _, entity, _, text in events.rows]
    assert rows == [
        (2, "intervention: A → D, allowed {D}"),
        (4, "end: 1.0 s (2 steps)"),
        (6, "intervention: A → D, allowed {D}"),
        (7, "end: 0.5 s (1 step)"),
    ]
    focus = log.focus
    assert focus is not None and (focus.start_s, focus.end_s) == (0.0, 5.0)  # 1.0-3, 2.0+3


def test_an_intervention_open_at_the_end_of_the_run_is_closed() -> None:
    log, _ = _log([_Step(0, 2, 2, 0b111), _Step(1, 2, 0, 0b001), _Step(2, 2, 0, 0b001)])
    events = Events()
    log.run_ended(events)
    assert [(r[0], r[2], r[4]) for r in events.rows] == [
        (2, P.EV_INTERVENTION, "end (run ended): 0.5 s (2 steps)")
    ]


def test_an_empty_allowed_set_is_an_error_event() -> None:
    _, events = _log([_Step(0, 2, -1, 0)])
    levels = {entity: level for _, _, entity, level, _ in events.rows}
    assert levels == {P.EV_INTERVENTION: "WARN", P.EV_EMPTY: "ERROR"}


def test_texts() -> None:
    assert (plural(1, "step"), plural(2, "step")) == ("1 step", "2 steps")
    assert (allowed_text(0b101), allowed_text(0)) == ("{D, A}", "∅")
    step: Any = _Step(3, 2, 1, 0b011)
    step.snapshot = type("S", (), {"ego": type("E", (), {"speed_mps": 7.0})(), "others": ()})()
    text = decision_text(step, 12.34)
    assert text.startswith("**step 3**, t = 1.5 s — ego 7.0 m/s, 12.3 m to its next conflict zone")
    assert "proposed **A** → applied **S** (**intervened**)" in text
    assert "allowed {D, S}" in text
