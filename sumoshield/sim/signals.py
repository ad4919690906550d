"""Traffic lights with fixed-time programs: their state at any time, past or future.

A static SUMO program (``<tlLogic type="static">``, not switched through TraCI)
runs its phases in order, each for its ``duration``, for ever; so from the phase
it is in and when that phase ends, the state of every link at any other time is
known. Actuated and other adaptive programs are not read (:func:`read_plans`
leaves them out): the shield then assumes nothing of their signals.

A link's state letter (SUMO's ``state`` string) counts as **red** for ``r`` and
``R`` only (``u``, red-yellow, is about to turn green; yellow lets a driver who
cannot stop pass). The ego may cross its stop line on a state of
:data:`EGO_MAY_CROSS`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final

from sumoshield.sim.scenario import RightOfWay

if TYPE_CHECKING:
    from sumoshield.sim.geometry import VehicleConflict

RED: Final[frozenset[str]] = frozenset("rR")
"""Link states in which SUMO's drivers do not cross the stop line (if they can stop)."""

EGO_MAY_CROSS: Final[frozenset[str]] = frozenset("GgyYsoO")
"""Link states in which the shielded ego may cross its own stop line (green, yellow,
a stop sign or no signal; the conflicts decide whom it yields to)."""

STEP_S: Final[float] = 1e-3
"""Just after a phase's end (SUMO's steps are longer: the next phase is reported)."""

LOOKAHEAD_S: Final[float] = 3600.0
"""How far ahead a red phase is followed to its end (a link red for ever: inf)."""


@dataclass(frozen=True, slots=True)
class SignalPlan:
    """A fixed-time program, anchored to one phase's end.

    Attributes:
        tls_id: The traffic light's id.
        durations: Phase durations, in program order.
        states: Phase states (one letter per link index).
        anchor_phase: A phase index ...
        anchor_end_s: ... and the simulation time at which it ends.
    """

    tls_id: str
    durations: tuple[float, ...]
    states: tuple[str, ...]
    anchor_phase: int
    anchor_end_s: float

    @property
    def cycle_s(self) -> float:
        return sum(self.durations)

    def phase_at(self, t: float) -> tuple[int, float]:
        """The phase SUMO reports at time ``t`` and the time it ends.

        A phase that SUMO says ends at ``e`` (``getNextSwitch``) is still reported
        at ``e`` itself and the next one from the following step: phase ``i``
        covers ``(e - duration_i, e]``.
        """
        n = len(self.durations)
        start = self.anchor_end_s - self.durations[self.anchor_phase]
        x = (t - start) % self.cycle_s
        if x < 1e-6:  # at a phase's end: still that phase (the one before the anchor's
            x += self.cycle_s  # start, a cycle on)
        i = self.anchor_phase
        while x > self.durations[i] + 1e-6:
            x -= self.durations[i]
            i = (i + 1) % n
        return i, t - x + self.durations[i]

    def state(self, link: int, t: float) -> str:
        """The state letter of link ``link`` at time ``t``."""
        return self.states[self.phase_at(t)[0]][link]

    def red_until(self, link: int, since_s: float, now_s: float) -> float:
        """When the link's red ends (the last time it is reported red), if it has been
        red since ``since_s`` to ``now_s`` (``-inf`` if it was not red all that
        while; ``inf`` if it never ends)."""
        t, end = since_s, -math.inf
        while True:
            i, phase_end = self.phase_at(t)
            if self.states[i][link] not in RED:
                return -math.inf if t <= now_s else end
            if phase_end - since_s > LOOKAHEAD_S:
                return math.inf
            end = phase_end
            t = phase_end + STEP_S

    def crossing_allowed(self, link: int, t: float) -> bool:
        """Whether the ego may cross its stop line at time ``t``."""
        return self.state(link, t) in EGO_MAY_CROSS


def read_plans(ls: Any) -> dict[str, SignalPlan]:
    """The fixed-time programs of a running SUMO (libsumo or TraCI), anchored now."""
    out = {}
    for tid in ls.trafficlight.getIDList():
        program = ls.trafficlight.getProgram(tid)
        logic = next(
            (lg for lg in ls.trafficlight.getAllProgramLogics(tid) if lg.programID == program),
            None,
        )
        if logic is None or int(logic.type) != 0:  # 0: static (TRAFFICLIGHT_TYPE_STATIC)
            continue
        phases = tuple(logic.phases)
        if not phases or any(p.duration <= 0 for p in phases):
            continue
        out[tid] = SignalPlan(
            tid,
            tuple(float(p.duration) for p in phases),
            tuple(str(p.state) for p in phases),
            int(ls.trafficlight.getPhase(tid)),
            float(ls.trafficlight.getNextSwitch(tid)),
        )
    return out


def held_until(
    plans: Mapping[str, SignalPlan],
    links: tuple[tuple[str, int], ...],
    since_s: float,
    now_s: float,
) -> float:
    """Until when every one of ``links`` stays red, if all were red since ``since_s``
    (``-inf``: some was not, or a light is not a fixed-time one, or no links)."""
    if not links:
        return -math.inf
    until = math.inf
    for tid, link in links:
        plan = plans.get(tid)
        if plan is None:
            return -math.inf
        until = min(until, plan.red_until(link, since_s, now_s))
    return until


MINOR_GREEN: Final[str] = "g"
"""A link that may pass only if no vehicle on a conflicting major link comes."""


def yields_until(
    plans: Mapping[str, SignalPlan],
    links: tuple[tuple[str, int], ...],
    ego: tuple[str, int] | None,
    now_s: float,
) -> float:
    """Until when every one of ``links`` is minor green while the ego's link ``ego`` at
    the same light is major green ('G'), from now (``-inf``: not so now; ``inf``:
    for good). Under ``right_of_way = "minor-green"`` such a stream yields to the
    ego (``docs/soundness.md``, assumption 14)."""
    if not links or ego is None or any(tid != ego[0] for tid, _ in links):
        return -math.inf
    plan = plans.get(ego[0])
    if plan is None:
        return -math.inf
    t, end = now_s, -math.inf
    while True:
        i, phase_end = plan.phase_at(t)
        state = plan.states[i]
        if state[ego[1]] != "G" or any(state[k] != MINOR_GREEN for _, k in links):
            return end
        if phase_end - now_s > LOOKAHEAD_S:
            return math.inf
        end = phase_end
        t = phase_end + STEP_S


def yield_until(
    rule: RightOfWay,
    plans: Mapping[str, SignalPlan],
    conflict: VehicleConflict,
    ego: tuple[str, int] | None,
    now_s: float,
) -> float:
    """Until when a stream yields to the ego under a right-of-way rule, from now
    (``-inf``: it does not now; ``inf``: for good, as at a junction without a light
    whose right-of-way table makes it yield to the ego: ``right_of_way =
    "priority"``). ``ego``: the ego's link at the stream's light
    (:meth:`ConflictGeometry.ego_link`)."""
    if rule is RightOfWay.NONE:
        return -math.inf
    if rule is RightOfWay.PRIORITY and conflict.yields_to_ego:
        return math.inf
    return yields_until(plans, conflict.signal_links, ego, now_s)
