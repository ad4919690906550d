"""The SUMO session behind a small interface.

:class:`SumoSession` owns one SUMO simulation, through libsumo (the default) or
through TraCI (the ``sumo`` binary, or ``sumo-gui`` to watch): one code path, the
backend's domain API (:mod:`sumoshield.sim.backend`). libsumo runs one
simulation per process and is not thread-safe: never open two libsumo sessions
at once in a process. Each decision step the runtime calls
:meth:`SumoSession.observe` once (one batched subscription read), sets the ego's
acceleration with :meth:`SumoSession.set_ego_speed_profile`, shows the shield's
verdict (:meth:`SumoSession.show_verdict`: in sumo-gui the ego's colour and the
delayed observations, :mod:`~sumoshield.sim.overlay`), then
calls :meth:`SumoSession.step` ``steps_per_decision`` times. The layers above
are tested on a scripted :class:`Simulator` that lives with the tests
(``tests/sim/fakes.py``).
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Protocol

from sumoshield.errors import SimulationError
from sumoshield.sim.backend import (
    DEFAULT_LAUNCH,
    GUI_VIEW,
    OTHERS_COLOUR,
    VERDICT_COLOURS,
    Backend,
    EgoVerdict,
    SumoConnection,
    SumoLaunch,
    import_libsumo,
)
from sumoshield.sim.geometry import ConflictGeometry, conflict_geometry
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.launch import start_sumo, sumo_options
from sumoshield.sim.modes import EGO_SPEED_MODE, STRESS_SPEED_MODE, OthersMode, SpeedMode
from sumoshield.sim.observation import ObservationMap, person_road_user
from sumoshield.sim.overlay import GUI_SCHEME, Observed, ShieldOverlay
from sumoshield.sim.scenario import FlowSpec, Scenario
from sumoshield.sim.signals import SignalPlan, read_plans
from sumoshield.sim.snapshot import CollisionRecord, RoadUser, Snapshot
from sumoshield.sim.stress import StressDriver


class Simulator(Protocol):
    """What the runtime loop needs from a simulator."""

    @property
    def time_s(self) -> float:
        """Current simulation time."""
        ...

    @property
    def ego_departed(self) -> bool:
        """The ego has entered the network."""
        ...

    @property
    def ego_arrived(self) -> bool:
        """The ego has reached the end of its route."""
        ...

    def step(self) -> tuple[CollisionRecord, ...]:
        """Advance one SUMO step; return the collisions SUMO reported in it."""
        ...

    def observe(self) -> Snapshot | None:
        """One batched read; None while the ego is not in the network."""
        ...

    def set_ego_speed_profile(self, acceleration_mps2: float) -> None:
        """Apply this acceleration on every step until the next call."""
        ...

    def collisions(self) -> tuple[CollisionRecord, ...]:
        """The collisions of the last step."""
        ...

    def show_verdict(self, verdict: EgoVerdict, ghosts: Sequence[Observed] | None) -> None:
        """Show this decision step's verdict and the observations it was decided on
        (None: nothing known). sumo-gui: the ego's colour, ghosts, believed regions
        and zones (:mod:`~sumoshield.sim.overlay`); headless: nothing."""
        ...

    def signal_plans(self) -> Mapping[str, SignalPlan]:
        """The network's fixed-time traffic-light programs (:mod:`~sumoshield.sim.signals`)."""
        ...

    def insertions(self) -> Mapping[str, float]:
        """When SUMO inserted each vehicle of the tracked streams it has inserted so
        far (a live mapping: id to the time after the step it departed in)."""
        ...


class Watched:
    """A :class:`Simulator` that hands every call to another one (``sim``): subclass
    it and override what a tool or a test watches, so a new method of the protocol
    reaches them without a copy to update."""

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim

    @property
    def time_s(self) -> float:
        return self.sim.time_s

    @property
    def ego_departed(self) -> bool:
        return self.sim.ego_departed

    @property
    def ego_arrived(self) -> bool:
        return self.sim.ego_arrived

    def step(self) -> tuple[CollisionRecord, ...]:
        return self.sim.step()

    def observe(self) -> Snapshot | None:
        return self.sim.observe()

    def set_ego_speed_profile(self, acceleration_mps2: float) -> None:
        self.sim.set_ego_speed_profile(acceleration_mps2)

    def collisions(self) -> tuple[CollisionRecord, ...]:
        return self.sim.collisions()

    def show_verdict(self, verdict: EgoVerdict, ghosts: Sequence[Observed] | None) -> None:
        self.sim.show_verdict(verdict, ghosts)

    def signal_plans(self) -> Mapping[str, SignalPlan]:
        return self.sim.signal_plans()

    def insertions(self) -> Mapping[str, float]:
        return self.sim.insertions()


class SumoSession:
    """One SUMO simulation of a scenario (a context manager).

    Example::

        with SumoSession(scenario) as sim:
            while sim.time_s < scenario.end_s and not sim.ego_arrived:
                snap = sim.observe()
                sim.set_ego_speed_profile(1.0)
                for _ in range(scenario.steps_per_decision):
                    sim.step()

    Args:
        scenario: The scenario to run.
        others: Who drives the other road users.
        geometry: Precomputed conflict geometry (computed if None).
        drive_ego: The harness commands the ego's speed
            (:meth:`set_ego_speed_profile`, :data:`EGO_SPEED_MODE`). False: SUMO's
            own driver model drives it, with SUMO's default speed mode (right of
            way, safe speed, its vType's acceleration bounds); the speed profile
            is then ignored.
        launch: Which SUMO (libsumo, the ``sumo`` binary or ``sumo-gui`` through
            TraCI), options passed through, and a folder to keep the run's
            ``.sumocfg`` and routes in.
        stress_walk_min_mps: Stress mode: the least speed of a pedestrian on a
            crossing (a ``keep-walking`` shield's; 0: it may stop there).
        stress_runs_red: Stress mode: vehicles run red lights too, walkers step onto red
            crossings.
    """

    def __init__(
        self,
        scenario: Scenario,
        others: OthersMode = OthersMode.SUMO,
        geometry: ConflictGeometry | None = None,
        drive_ego: bool = True,
        launch: SumoLaunch = DEFAULT_LAUNCH,
        stress_walk_min_mps: float = 0.0,
        stress_runs_red: bool = False,
    ) -> None:
        self.scenario = scenario
        self.stress_walk_min_mps = stress_walk_min_mps
        self.stress_runs_red = stress_runs_red
        self.others = others
        self.drive_ego = drive_ego
        self.launch = launch
        self.geometry = geometry if geometry is not None else conflict_geometry(scenario)
        self._map = ObservationMap(scenario, self.geometry)
        self._conn: SumoConnection | None = None
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self._tracked: dict[str, FlowSpec] = {}
        self._inserted: dict[str, float] = {}
        self._ego_departed = False
        self._ego_arrived = False
        self._ego_speed = 0.0
        self._ego_accel = 0.0
        self._time = 0.0
        self._last: tuple[CollisionRecord, ...] = ()
        self._stress: Any = None
        self._signals: dict[str, SignalPlan] | None = None
        self._overlay: ShieldOverlay | None = None
        self._ego: RoadUser | None = None

    # -- lifecycle ---------------------------------------------------------
    def __enter__(self) -> SumoSession:
        self._tmp = tempfile.TemporaryDirectory(prefix="sumoshield-")
        try:
            self._conn, self._overlay = start_sumo(
                self.scenario, self.geometry, self.launch, Path(self._tmp.name)
            )
            if self.others is OthersMode.STRESS:
                self._stress = StressDriver(
                    self.scenario, self.geometry, self.stress_walk_min_mps, self.stress_runs_red
                )
                if self._stress.yielding:
                    self._stress.plans = self.signal_plans()
        except BaseException:
            self._close()
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._close()

    def _close(self) -> None:
        try:
            if self._conn is not None:
                self._conn.close()
        finally:
            self._conn = None
            if self._tmp is not None:
                self._tmp.cleanup()
                self._tmp = None

    @property
    def connection(self) -> SumoConnection:
        """The open SUMO connection."""
        if self._conn is None:
            raise SimulationError("The SUMO session is not open.")
        return self._conn

    @property
    def api(self) -> Any:
        """The live SUMO API (the libsumo module or a TraCI connection; the same
        domain API: ``api.vehicle``, ``api.person``, ``api.simulation``, ...)."""
        return self.connection.api

    # -- Simulator ---------------------------------------------------------
    @property
    def time_s(self) -> float:
        """Current simulation time."""
        return self._time

    @property
    def ego_departed(self) -> bool:
        """The ego has entered the network."""
        return self._ego_departed

    @property
    def ego_arrived(self) -> bool:
        """The ego has reached the end of its route."""
        return self._ego_arrived

    @property
    def ego_speed_mps(self) -> float:
        """The speed last commanded to (and applied by) SUMO for the ego."""
        return self._ego_speed

    def set_ego_speed_profile(self, acceleration_mps2: float) -> None:
        """Apply ``acceleration_mps2`` on every following step until the next call.

        Each step the ego's speed is set to ``v + a * dt``, clamped to
        ``[0, max_speed_mps]``; with :data:`EGO_SPEED_MODE` SUMO applies it as is.
        """
        self._ego_accel = float(acceleration_mps2)

    def step(self) -> tuple[CollisionRecord, ...]:
        """Advance one SUMO step; return the collisions SUMO reported in it."""
        conn = self.connection
        ls = conn.api
        dt = self.scenario.step_length_s
        if self.drive_ego and self._ego_departed and not self._ego_arrived:
            v = self._ego_speed + self._ego_accel * dt
            self._ego_speed = min(max(v, 0.0), self.scenario.ego.max_speed_mps)
            ls.vehicle.setSpeed(EGO_ID, self._ego_speed)
        if self._stress is not None:
            self._stress.before_step(ls, self._tracked_ids(), self._time)
        try:
            ls.simulationStep()
        except conn.errors as err:  # TraCI: SUMO has gone (its window closed, a crash)
            detail = conn.sumo_error() or str(err)
            if conn.has_gui:
                detail += " (was sumo-gui's window closed?)"
            raise SimulationError(f"SUMO stopped at {self._time:.1f} s: {detail}") from None
        self._time = float(ls.simulation.getTime())
        self._after_step(ls)
        self._last = tuple(
            CollisionRecord(
                time_s=self._time,
                collider=col.collider,
                victim=col.victim,
                kind=col.type,
                lane_id=col.lane,
                pos_m=float(col.pos),
            )
            for col in ls.simulation.getCollisions()
        )
        return self._last

    def collisions(self) -> tuple[CollisionRecord, ...]:
        """The collisions of the last step."""
        return self._last

    def signal_plans(self) -> Mapping[str, SignalPlan]:
        """The fixed-time programs, read once (they run unchanged: nothing switches them)."""
        if self._signals is None:
            self._signals = read_plans(self.connection.api)
        return self._signals

    def insertions(self) -> Mapping[str, float]:
        return self._inserted

    def show_verdict(self, verdict: EgoVerdict, ghosts: Sequence[Observed] | None) -> None:
        """In sumo-gui: colour the ego by the shield's verdict and draw the observations
        it was decided on (``ghosts``; None: nothing known) with what the shield
        believes of them (:class:`~sumoshield.sim.overlay.ShieldOverlay`). Headless:
        nothing (no POI or polygon call)."""
        if self._overlay is None or not self._ego_departed or self._ego_arrived:
            return
        api = self.connection.api
        api.vehicle.setColor(EGO_ID, VERDICT_COLOURS[verdict])
        self._overlay.draw(api, self._ego, ghosts)

    def _tracked_ids(self) -> dict[str, FlowSpec]:
        return dict(self._tracked)

    def _after_step(self, ls: Any) -> None:
        c = self.connection.constants
        sub = ls.simulation.getSubscriptionResults()
        vvars = [c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED, c.VAR_LANE_ID, c.VAR_LANEPOSITION]
        pvars = [c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED, c.VAR_ROAD_ID, c.VAR_LANEPOSITION]
        for vid in sub.get(c.VAR_DEPARTED_VEHICLES_IDS, ()):
            if vid == EGO_ID:
                self._ego_departed = True
                self._ego_speed = self.scenario.ego.depart_speed_mps
                if self.drive_ego:
                    ls.vehicle.setSpeedMode(EGO_ID, int(EGO_SPEED_MODE))
                    ls.vehicle.setSpeed(EGO_ID, self._ego_speed)
                ls.vehicle.setLaneChangeMode(EGO_ID, 0)  # it keeps the lane chain of its path
                ls.vehicle.subscribe(EGO_ID, vvars)
                if self._overlay is not None:
                    ls.gui.setSchema(GUI_VIEW, GUI_SCHEME)
                continue
            flow = self._map.flow_of(vid)
            if flow is None:
                continue
            crossing = self._map.crosses(flow)
            if self._map.tracks_vehicles_of(flow):
                self._inserted[vid] = self._time
                self._tracked[vid] = flow
                ls.vehicle.subscribe(vid, vvars)
                if self.connection.has_gui:
                    ls.vehicle.setColor(vid, OTHERS_COLOUR)
                # Stress drives crossing traffic only: a stress-driven follower would
                # run into the ego, which no shield of the ego can prevent.
                if self._stress is not None and crossing:
                    self._stress.on_depart(ls, vid, flow)
        if self.geometry.crossings:
            for pid in sub.get(c.VAR_DEPARTED_PERSONS_IDS, ()):
                flow = self._map.flow_of(pid)
                if flow is not None:
                    self._tracked[pid] = flow
                    ls.person.subscribe(pid, pvars)
                    if self._stress is not None:
                        self._stress.on_depart(ls, pid, flow)
        for vid in sub.get(c.VAR_ARRIVED_VEHICLES_IDS, ()):
            if vid == EGO_ID:
                self._ego_arrived = True
            self._tracked.pop(vid, None)
        for pid in sub.get(c.VAR_ARRIVED_PERSONS_IDS, ()):
            self._tracked.pop(pid, None)

    def observe(self) -> Snapshot | None:
        """One batched read of the ego and every relevant road user.

        Returns None while the ego is not in the network.
        """
        if not self._ego_departed or self._ego_arrived:
            return None
        ls, c = self.api, self.connection.constants
        vehicles = ls.vehicle.getAllSubscriptionResults()
        persons = ls.person.getAllSubscriptionResults() if self.geometry.crossings else {}
        snapshot = self._map.snapshot(self._time, self._tracked, vehicles, persons, c)
        if snapshot is not None:
            self._ego = snapshot.ego
        return snapshot


__all__ = [
    "EGO_SPEED_MODE",
    "STRESS_SPEED_MODE",
    "Backend",
    "EgoVerdict",
    "OthersMode",
    "Simulator",
    "SpeedMode",
    "SumoLaunch",
    "SumoSession",
    "Watched",
    "import_libsumo",
    "person_road_user",
    "sumo_options",
]
