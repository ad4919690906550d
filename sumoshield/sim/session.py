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

import dataclasses
import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Protocol

from sumoshield import inputs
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
    open_connection,
)
from sumoshield.sim.geometry import ConflictGeometry, conflict_geometry, nearest_crossing_distance
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.modes import EGO_SPEED_MODE, STRESS_SPEED_MODE, OthersMode, SpeedMode
from sumoshield.sim.overlay import GUI_SCHEME, Observed, ShieldOverlay, write_view_settings
from sumoshield.sim.replay import keep_sumo_files
from sumoshield.sim.routes import write_routes
from sumoshield.sim.scenario import FlowSpec, RoadUserKind, Scenario
from sumoshield.sim.signals import SignalPlan, read_plans
from sumoshield.sim.snapshot import CollisionRecord, RoadUser, Snapshot
from sumoshield.sim.stress import StressDriver
from sumoshield.sim.sumo_args import output_paths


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


def sumo_options(scenario: Scenario, route_file: Path) -> list[str]:
    """The SUMO command line of a scenario (without the binary)."""
    return [
        "--net-file", str(scenario.network),
        "--route-files", str(route_file),
        "--step-length", repr(scenario.step_length_s),
        "--seed", str(scenario.seed),
        "--begin", repr(scenario.begin_s),
        "--end", repr(scenario.end_s),
        "--collision.check-junctions", "true",
        "--collision.action", "warn",
        "--intermodal-collision.action", "warn",
        "--collision.mingap-factor", "0",
        "--time-to-teleport", "-1",
        "--time-to-teleport.disconnected", "-1",
        "--pedestrian.model", "striping",
        "--no-step-log", "true",
        "--no-warnings", "true",
        "--duration-log.disable", "true",
        "--verbose", "false",
    ]  # fmt: skip


@dataclass(slots=True)
class _Tracked:
    flow: FlowSpec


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
        stress_runs_red: Stress mode: vehicles run red lights too.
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
        self._places = self.geometry.by_stream()
        self._conn: SumoConnection | None = None
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self._flows = {f.id: f for f in scenario.flows}
        self._tracked: dict[str, _Tracked] = {}
        self._ego_departed = False
        self._ego_arrived = False
        self._ego_speed = 0.0
        self._ego_accel = 0.0
        self._time = 0.0
        self._last: tuple[CollisionRecord, ...] = ()
        self._stress: Any = None
        self._ego_path_m = 0.0
        self._signals: dict[str, SignalPlan] | None = None
        self._overlay: ShieldOverlay | None = None
        self._ego: RoadUser | None = None

    # -- lifecycle ---------------------------------------------------------
    def __enter__(self) -> SumoSession:
        self._tmp = tempfile.TemporaryDirectory(prefix="sumoshield-")
        try:
            ego_lane = int(self.geometry.ego_path.lane_ids[0].rsplit("_", 1)[1])
            routes = write_routes(self.scenario, Path(self._tmp.name) / "routes.rou.xml", ego_lane)
            options = sumo_options(self.scenario, routes)
            if self.launch.keep_files is not None:
                keep_sumo_files(self.launch.keep_files, options, routes)
            passed = [*self.scenario.sumo_options, *self.launch.options]
            for out in output_paths(passed):
                inputs.make_dir(out.parent, "SUMO output", of=out)
            if self.launch.backend is Backend.GUI:
                settings = write_view_settings(Path(self._tmp.name))
                passed = [*passed, "--gui-settings-file", str(settings)]
                self._overlay = ShieldOverlay(self.scenario, self.geometry)
            self._conn = open_connection(
                self.launch.backend, [*options, *passed], self.launch.gui_delay_ms
            )
            conn = self._conn
            c = conn.constants
            subscribed = [
                c.VAR_DEPARTED_VEHICLES_IDS,
                c.VAR_ARRIVED_VEHICLES_IDS,
                c.VAR_DEPARTED_PERSONS_IDS,
                c.VAR_ARRIVED_PERSONS_IDS,
            ]
            try:
                conn.api.simulation.subscribe(subscribed)
            except conn.errors as err:  # TraCI: SUMO stopped right after starting
                raise SimulationError(f"SUMO failed to start: {conn.sumo_error() or err}") from None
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
        return {k: v.flow for k, v in self._tracked.items()}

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
            flow = self._flow_of(vid)
            if flow is None:
                continue
            crossing = flow.id in self._places
            if crossing or flow.id in self.geometry.in_lane:
                self._tracked[vid] = _Tracked(flow)
                ls.vehicle.subscribe(vid, vvars)
                if self.connection.has_gui:
                    ls.vehicle.setColor(vid, OTHERS_COLOUR)
                # Stress drives crossing traffic only: a stress-driven follower would
                # run into the ego, which no shield of the ego can prevent.
                if self._stress is not None and crossing:
                    self._stress.on_depart(ls, vid, flow)
        if self.geometry.crossings:
            for pid in sub.get(c.VAR_DEPARTED_PERSONS_IDS, ()):
                flow = self._flow_of(pid)
                if flow is not None:
                    self._tracked[pid] = _Tracked(flow)
                    ls.person.subscribe(pid, pvars)
                    if self._stress is not None:
                        self._stress.on_depart(ls, pid, flow)
        for vid in sub.get(c.VAR_ARRIVED_VEHICLES_IDS, ()):
            if vid == EGO_ID:
                self._ego_arrived = True
            self._tracked.pop(vid, None)
        for pid in sub.get(c.VAR_ARRIVED_PERSONS_IDS, ()):
            self._tracked.pop(pid, None)

    def _flow_of(self, sumo_id: str) -> FlowSpec | None:
        """The flow (or demand stream) a SUMO id belongs to: TOML flows name their road
        users ``<flow id>.<n>``; the demand keeps its files' ids
        (:meth:`~sumoshield.sim.demand.Demand.stream_of`)."""
        demand = self.scenario.demand
        stream = None if demand is None else demand.stream_of(sumo_id)
        if stream is not None:
            return self._flows[stream]
        return self._flows.get(sumo_id.rpartition(".")[0])

    def observe(self) -> Snapshot | None:
        """One batched read of the ego and every relevant road user.

        Returns None while the ego is not in the network.
        """
        if not self._ego_departed or self._ego_arrived:
            return None
        ls, c = self.api, self.connection.constants
        vehicles = ls.vehicle.getAllSubscriptionResults()
        persons = ls.person.getAllSubscriptionResults() if self.geometry.crossings else {}
        ego_vars = vehicles.get(EGO_ID)
        if ego_vars is None:
            return None
        ego = self._vehicle_user(EGO_ID, EGO_ID, self.scenario.ego.length_m, ego_vars, c)
        if ego is None or ego.path_m is None:
            raise SimulationError(f"The ego left its route (lane {ego_vars[c.VAR_LANE_ID]}).")
        self._ego_path_m = ego.path_m
        self._ego = ego
        others: list[RoadUser] = []
        for uid in sorted(self._tracked):
            flow = self._tracked[uid].flow
            if flow.kind is RoadUserKind.VEHICLE:
                values = vehicles.get(uid)
                user = (
                    None
                    if values is None
                    else self._vehicle_user(uid, flow.id, flow.length_m, values, c)
                )
            else:
                values = persons.get(uid)
                user = None if values is None else self._person_user(uid, flow, values, c)
            if user is not None and self._sensed(user, flow):
                others.append(user)
        return Snapshot(self._time, ego, tuple(others))

    def _sensed(self, user: RoadUser, flow: FlowSpec) -> bool:
        """Within the scenario's sensing range of its conflict zone."""
        limit = self.scenario.sensing_range_m
        if user.kind is RoadUserKind.VEHICLE:
            if user.path_m is not None and abs(user.path_m - self._ego_path_m) <= limit:
                return True  # in the ego's lane, within the range of the ego
            # Within range of any place's zone: then seen at each (more than the
            # range promises at the farther places, never less).
            return min([user.dist_to_zone_m, *(d for d, _ in user.places)]) <= limit
        size = max(flow.length_m, flow.width_m)
        return nearest_crossing_distance(self.geometry.crossings, size, user.x_m, user.y_m) <= limit

    def _vehicle_user(
        self, uid: str, stream: str, length: float, values: dict[int, Any], c: Any
    ) -> RoadUser | None:
        lane, pos = values[c.VAR_LANE_ID], float(values[c.VAR_LANEPOSITION])
        path_m = self.geometry.ego_path.coordinate(lane, pos)
        diverging = False
        places: list[tuple[float, float]] = []
        if path_m is None and stream != EGO_ID:
            split = self.geometry.diverging_at(lane)
            path_m = None if split is None else split + pos  # leaving the ego's lanes
            diverging = split is not None
        if stream == EGO_ID:
            zone = self.geometry.ego_zone
            dist = None if path_m is None else zone.entry_m - path_m
            zone_length = zone.length_m
        else:
            conflicts = self._places.get(stream, ())
            if not conflicts:
                if stream not in self.geometry.in_lane:
                    return None
                dist, zone_length = math.inf, 0.0  # only ever in the ego's lanes
            else:
                dist = conflicts[0].dist_to_zone(lane, pos)
                zone_length = conflicts[0].zone_length_m
                for place in conflicts[1:]:
                    d = place.dist_to_zone(lane, pos)
                    if d is None:
                        dist = None
                        break
                    places.append((d, place.zone_length_m))
            if dist is None:
                raise SimulationError(
                    f"Vehicle {uid} of flow {stream!r} is on lane {lane}, which is on none "
                    "of its route's lane chains."
                )
        if dist is None:
            return None
        x, y = values[c.VAR_POSITION]
        return RoadUser(
            id=uid,
            kind=RoadUserKind.VEHICLE,
            stream_id=stream,
            x_m=float(x),
            y_m=float(y),
            angle_deg=float(values[c.VAR_ANGLE]),
            speed_mps=float(values[c.VAR_SPEED]),
            length_m=length,
            dist_to_zone_m=dist,
            zone_length_m=zone_length,
            path_m=path_m,
            diverging=diverging,
            places=tuple(places),
        )

    def _person_user(self, uid: str, flow: FlowSpec, values: dict[int, Any], c: Any) -> RoadUser:
        crossing = self.geometry.crossings[0]
        x, y = (float(v) for v in values[c.VAR_POSITION])
        angle = float(values[c.VAR_ANGLE])
        user = person_road_user(uid, flow, x, y, angle, float(values[c.VAR_SPEED]), crossing)
        edge = str(values[c.VAR_ROAD_ID])
        return dataclasses.replace(user, edge_id=edge, edge_pos_m=float(values[c.VAR_LANEPOSITION]))


def person_road_user(
    uid: str,
    flow: FlowSpec,
    x_m: float,
    y_m: float,
    angle_deg: float,
    speed_mps: float,
    crossing: Any,
) -> RoadUser:
    """Build a pedestrian's :class:`RoadUser` on a crossing's axis."""
    size = max(flow.length_m, flow.width_m)
    coord = crossing.crossing_coordinate(x_m, y_m)
    direction = crossing.axial_direction(angle_deg)
    zone = crossing.pedestrian_zone
    front = coord + direction * size / 2
    dist = zone.entry_m - front if direction > 0 else front - zone.exit_m
    return RoadUser(
        id=uid,
        kind=RoadUserKind.PERSON,
        stream_id=flow.id,
        x_m=x_m,
        y_m=y_m,
        angle_deg=angle_deg,
        speed_mps=speed_mps,
        length_m=size,
        dist_to_zone_m=dist,
        zone_length_m=zone.length_m,
        crossing_coord_m=coord,
        direction=direction,
    )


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
]
