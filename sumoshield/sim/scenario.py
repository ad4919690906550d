"""Typed, validated scenario configuration (TOML into frozen dataclasses).

A scenario names the network, the SUMO step and the decision period, the ego
(route, vehicle type and the reckless agent's target speed), the other road users
as flows with a density knob, the observation delay and the shield spec. Every key
carries its unit in its name. Any unknown or mistyped key, wrong type, value out of
range, missing network or a decision period that is not a whole multiple of the
step raises :class:`~sumoshield.errors.ConfigError` with one line naming the file
and the key, e.g.::

    The 'delay_steps' parameter of scenario intersection.toml must be an int in
    [0, 8]. Got -1 instead.
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Final, NoReturn, TypeVar

from sumoshield.data import locate
from sumoshield.errors import ConfigError
from sumoshield.games.longitudinal import action_accelerations
from sumoshield.inputs import read_toml
from sumoshield.sim import files
from sumoshield.sim.budget import MAX_DELAY_STEPS, DelayBudget
from sumoshield.sim.demand import Demand, OwnEdgeTraffic, PickedEgo, Stream, read_demand
from sumoshield.sim.ids import EGO_ID, EGO_TYPE
from sumoshield.sim.network import NetworkFacts, read_network
from sumoshield.sim.sumo_args import check_pass_through

DEFAULT_SENSING_RANGE_M: Final[float] = 250.0
"""The sensing range of a scenario that names none (the bundled ones see this far)."""

DEFAULT_MAX_CONSECUTIVE_LOSSES: Final[int] = 3
"""Lost frames in a row that a drop-mode shield is solved for by default."""

MAX_DENSITY_PER_H: Final[float] = 20000.0
"""The largest density of a TOML flow, in road users per hour per direction: its
``veh_per_h`` / ``persons_per_h``, and a density override
(:meth:`Scenario.with_overrides`, a sweep's ``density_per_h``)."""

_E = TypeVar("_E", bound=enum.Enum)


class DelayMode(enum.Enum):
    """How the delay injector delays observations."""

    FIXED = "fixed"
    """Every observation arrives exactly ``delay_steps`` decision steps late."""
    RANDOM = "random"
    """Each observation arrives after a seeded random delay in [0, delay_steps]."""
    DROP = "drop"
    """Fixed delay, and each step's frame of observations is lost with
    ``drop_probability``; at most ``max_consecutive_losses`` in a row are assumed."""

    def counted_losses(self, max_consecutive_losses: int) -> int:
        """The lost frames in a row that make an observation older than the delay:
        ``max_consecutive_losses`` in drop mode, none in the others (nothing is lost)."""
        return max_consecutive_losses if self is DelayMode.DROP else 0


class RoadUserKind(enum.Enum):
    """The kind of a road user (one game per kind)."""

    VEHICLE = "vehicle"
    PERSON = "person"


class RightOfWay(enum.Enum):
    """What the composed shield assumes of right of way (``docs/soundness.md``)."""

    NONE = "none"
    """Nothing: any crossing vehicle may come whenever its bounds let it."""
    MINOR_GREEN = "minor-green"
    """At a fixed-time traffic light, a vehicle whose link is minor green ('g')
    while the ego's is major green ('G') yields to the ego if it can still stop
    where it waits (opt-in: SUMO's junction model, assumption 14)."""
    PRIORITY = "priority"
    """``minor-green``, and at junctions without a light, a vehicle whose link must
    yield to the ego's in the network's right-of-way table (a minor road, a stop
    sign, a left turn across the ego's lane) yields to the ego if it can still
    stop where it waits (opt-in, assumption 14)."""


class PedestrianAssumption(enum.Enum):
    """What the shield assumes of pedestrians (``docs/soundness.md``)."""

    ROUTE_FOLLOWING = "route-following"
    """Their progress along their walking route never decreases (beyond the
    displacement allowance); they may stop and wait anywhere."""
    PLANAR = "planar"
    """They may turn and walk anywhere at any moment."""
    KEEP_WALKING = "keep-walking"
    """Route-following, and on a crossing they keep walking towards its end at no
    less than a least speed (opt-in; measured from SUMO)."""


class PedestrianSignals(enum.Enum):
    """What the composed shield assumes of pedestrians at traffic lights
    (``docs/soundness.md``, assumption 20)."""

    NOT_ASSUMED = "not-assumed"
    """Nothing: a walker at a red crossing may step onto it at any moment."""
    OBEYED = "obeyed"
    """A walker does not step onto a crossing while its fixed-time light shows it
    red (opt-in: SUMO's walkers do so unless SUMO's striping model has them
    *jammed*, measured by ``tools/measure_pedestrian_red.py``)."""


@dataclass(frozen=True, slots=True)
class EgoSpec:
    """The ego vehicle: route, departure, vehicle type and reckless target speed.

    Attributes:
        route: Edge ids the ego drives, in order.
        depart_s: Departure time.
        depart_speed_mps: Speed at insertion.
        length_m: Vehicle length (SUMO's ``length``).
        width_m: Vehicle width (SUMO's ``width``).
        max_speed_mps: Hard speed cap (SUMO's ``maxSpeed``).
        accel_mps2: Largest acceleration of the game's "accelerate" action.
        decel_mps2: Deceleration of the game's "brake" action.
        emergency_decel_mps2: Largest possible deceleration (emergency braking).
        target_speed_mps: The reckless agent's desired speed.
    """

    route: tuple[str, ...]
    depart_s: float
    depart_speed_mps: float
    length_m: float
    width_m: float
    max_speed_mps: float
    accel_mps2: float
    decel_mps2: float
    emergency_decel_mps2: float
    target_speed_mps: float

    @property
    def action_accelerations_mps2(self) -> tuple[float, float, float]:
        """The acceleration of each of the game's actions (``D``, ``S``, ``A``:
        :func:`~sumoshield.games.longitudinal.action_accelerations`)."""
        return action_accelerations(self.decel_mps2, self.accel_mps2)


@dataclass(frozen=True, slots=True)
class FlowSpec:
    """A stream of other road users along one route (one direction).

    Speeds: SUMO draws each road user's speed factor from
    ``normc(1, speed_dev, speed_factor_min, speed_factor_max)``; its desired speed is at most
    ``max_speed_mps * speed_factor_max``, and the vType's hard cap ``maxSpeed`` is
    set to exactly that value, so :attr:`top_speed_mps` bounds every speed SUMO
    (or the stress driver) can produce.

    Attributes:
        id: Flow id; road users are named ``<id>.<n>``.
        kind: Vehicle or person.
        route: Edge ids (vehicles: driven; persons: walked).
        per_h: Density in road users per hour (``veh_per_h`` / ``persons_per_h``).
        begin_s: First possible departure.
        depart_pos_m: Departure position on the first edge (None: SUMO default).
        arrival_pos_m: Arrival position on the last edge (None: SUMO default).
        length_m: Body length.
        width_m: Body width.
        max_speed_mps: Nominal top speed (SUMO ``desiredMaxSpeed``).
        speed_factor_max: Largest speed factor.
        speed_factor_min: Smallest speed factor (SUMO's default truncation 0.2;
            a demand file's persons: 0, not known).
        speed_dev: Standard deviation of the speed factor distribution.
        accel_mps2: Largest acceleration (vehicles; persons change speed at once).
        decel_mps2: Normal deceleration (vehicles).
        emergency_decel_mps2: Largest deceleration (vehicles).
        sigma: Krauss driver imperfection in [0, 1] (vehicles).
        ignore_foe_prob: Probability that a driver ignores a foe with lower
            priority or already inside the junction (SUMO ``jmIgnoreFoeProb`` and
            ``jmIgnoreJunctionFoeProb``); 1 models drivers who do not expect a
            right-of-way violator (vehicles).
    """

    id: str
    kind: RoadUserKind
    route: tuple[str, ...]
    per_h: float
    begin_s: float
    depart_pos_m: float | None
    arrival_pos_m: float | None
    length_m: float
    width_m: float
    max_speed_mps: float
    speed_factor_max: float
    speed_dev: float
    accel_mps2: float
    decel_mps2: float
    emergency_decel_mps2: float
    sigma: float
    ignore_foe_prob: float = 0.0
    depart_pos_max_m: float | None = None
    """The farthest insertion position on the first edge (demand streams inserted
    anywhere on it); None: only ``depart_pos_m``."""
    depart_speed_max_mps: float | None = None
    """The fastest insertion speed (demand streams); None: any up to the top speed
    (TOML flows insert with ``departSpeed="max"``)."""
    vclass: str = "passenger"
    """SUMO vehicle class: which lanes its route's lane chains may use."""
    speed_factor_min: float = 0.2
    from_demand: bool = False
    """A stream of the scenario's demand files: SUMO inserts its road users as the
    files say (``per_h`` is not used)."""
    lane_speed_factor: float | None = None
    """Vehicles of the demand: their speed factor's largest value (:attr:`lane_factor`);
    None: ``speed_factor_max``, the TOML flows' (their vType's ``speedFactor``)."""

    @property
    def lane_factor(self) -> float:
        """Vehicles: on a lane, SUMO drives them no faster than its speed limit times
        this (inf for persons: not used)."""
        if self.kind is not RoadUserKind.VEHICLE:
            return math.inf
        return self.speed_factor_max if self.lane_speed_factor is None else self.lane_speed_factor

    @property
    def top_speed_mps(self) -> float:
        """The largest speed this flow's road users can ever have."""
        return self.max_speed_mps * self.speed_factor_max

    @property
    def slowest_desired_mps(self) -> float:
        """The least desired speed SUMO can draw for this flow's road users (0 for a
        demand file's: its speed factor distribution is not read)."""
        if self.from_demand:
            return 0.0
        return self.max_speed_mps * (1.0 if self.speed_dev == 0.0 else self.speed_factor_min)


@dataclass(frozen=True, slots=True)
class Scenario:
    """A validated scenario.

    Attributes:
        name: Scenario name (the TOML file's stem).
        source: The TOML file it was read from (for messages).
        network: Resolved path of the ``.net.xml``.
        step_length_s: SUMO step length.
        decision_period_s: Time between two shield decisions.
        duration_s: Simulated time of a run, from ``begin_s``.
        seed: Seed of SUMO and of every random choice of the harness.
        ego: The ego vehicle.
        flows: The other road users.
        delay_steps: The observation delay a run injects, in decision steps (the
            shield's bound too unless a run gives another: :mod:`.budget`).
        delay_mode: How observations are delayed.
        drop_probability: Probability to lose a step's frame (``drop`` mode).
        shield: Path of the shield spec, or None.
        sensing_range_m: How far from its conflict zone a road user is seen (vehicles:
            along its path; pedestrians: planar distance to the conflict region).
            Beyond it a road user is not observed at all.
        max_consecutive_losses: Lost frames in a row the shield is sound under
            (``drop`` mode); it is solved for delays up to ``delay_steps`` plus this.
        sumo_options: SUMO options passed through (``[sumo] options``: outputs only,
            see :mod:`sumoshield.sim.sumo_args`).
        demand: The road users of the scenario's ``demand`` route files (their
            streams are among :attr:`flows`), or None.
        shield_auto: ``shield = "auto"``: the shield spec is derived from the
            scenario itself (:func:`sumoshield.abstraction.binding.auto_spec`).
        pedestrians: What a derived (``auto``) shield assumes of pedestrians; a
            named spec declares it in its ``[assumptions]``.
        right_of_way: What the composed shield assumes of right of way.
        pedestrian_signals: What the composed shield assumes of pedestrians at
            traffic lights.
        begin_s: SUMO's begin time (``--begin``): a city demand starting at 7 am
            (25,200 s) need not simulate seven empty hours. Departures are in
            SUMO's time; a demand's road users departing before it are not inserted.
    """

    name: str
    source: Path
    network: Path
    step_length_s: float
    decision_period_s: float
    duration_s: float
    seed: int
    ego: EgoSpec
    flows: tuple[FlowSpec, ...]
    delay_steps: int
    delay_mode: DelayMode
    drop_probability: float
    shield: Path | None
    sensing_range_m: float = DEFAULT_SENSING_RANGE_M
    max_consecutive_losses: int = DEFAULT_MAX_CONSECUTIVE_LOSSES
    sumo_options: tuple[str, ...] = ()
    demand: Demand | None = None
    shield_auto: bool = False
    pedestrians: PedestrianAssumption = PedestrianAssumption.ROUTE_FOLLOWING
    begin_s: float = 0.0
    right_of_way: RightOfWay = RightOfWay.NONE
    pedestrian_signals: PedestrianSignals = PedestrianSignals.NOT_ASSUMED

    @property
    def end_s(self) -> float:
        """When the run ends (SUMO's ``--end``): ``begin_s + duration_s``."""
        return self.begin_s + self.duration_s

    @property
    def has_toml_flows(self) -> bool:
        """Some of its traffic is TOML flows, which a density sets (the traffic of
        demand files is what the files say)."""
        return any(not f.from_demand for f in self.flows)

    @property
    def steps_per_decision(self) -> int:
        """Number of SUMO steps in one decision period."""
        return round(self.decision_period_s / self.step_length_s)

    def with_overrides(
        self,
        *,
        delay: int | None = None,
        seed: int | None = None,
        density_per_h: float | None = None,
        density_scale: float | None = None,
        delay_mode: DelayMode | None = None,
        shield: Path | None = None,
        pedestrians: PedestrianAssumption | None = None,
        right_of_way: RightOfWay | None = None,
        pedestrian_signals: PedestrianSignals | None = None,
    ) -> Scenario:
        """Return a copy with some parameters replaced.

        Args:
            delay: New ``delay_steps``.
            seed: New seed.
            density_per_h: New density of every TOML flow, in road users per hour
                (the flows of demand files keep their files' traffic).
            density_scale: Factor applied to every TOML flow's density (after
                ``density_per_h``).
            delay_mode: New delay mode.
            shield: New shield spec path.
            pedestrians: New pedestrian assumption (of a derived shield).
            right_of_way: New right-of-way assumption (of the composed shield).
            pedestrian_signals: New assumption of pedestrians at traffic lights (of
                the composed shield).

        Raises:
            ConfigError: If an override is out of range.
        """
        label = f"scenario {self.source.name} (override)"
        changes: dict[str, Any] = {}
        if delay is not None:
            _check_int(label, "delay_steps", delay, 0, MAX_DELAY_STEPS)
            changes["delay_steps"] = delay
        if seed is not None:
            _check_int(label, "seed", seed, 0, 2**31 - 1)
            changes["seed"] = seed
        if density_per_h is not None:
            per_h = _check_float(
                label, "density_per_h", density_per_h, 0.0, MAX_DENSITY_PER_H, lo_open=False
            )
            if not self.has_toml_flows:
                raise ConfigError(
                    f"The 'density_per_h' override of {label} sets the density of its TOML "
                    "flows, but all its traffic comes from its demand files; leave it out."
                )
            changes["flows"] = _with_density(self.flows, lambda _: per_h)
        if density_scale is not None:
            _check_float(label, "density_scale", density_scale, 0.0, 100.0, lo_open=False)
            flows = changes.get("flows", self.flows)
            changes["flows"] = _with_density(flows, lambda f: f.per_h * density_scale)
        if delay_mode is not None:
            changes["delay_mode"] = delay_mode
        _check_history(
            label,
            changes.get("delay_steps", self.delay_steps),
            changes.get("delay_mode", self.delay_mode),
            self.max_consecutive_losses,
        )
        if shield is not None:
            changes["shield"] = shield
        if pedestrians is not None and pedestrians is not self.pedestrians:
            if not self.shield_auto:
                raise ConfigError(
                    f"The 'pedestrians' override of {label} applies to shield = \"auto\"; "
                    f"its shield spec {self.shield.name if self.shield else '?'} declares "
                    "the assumption in its [assumptions]."
                )
            changes["pedestrians"] = pedestrians
        if right_of_way is not None:
            changes["right_of_way"] = right_of_way
        if pedestrian_signals is not None:
            changes["pedestrian_signals"] = pedestrian_signals
        return replace(self, **changes)


def _with_density(
    flows: tuple[FlowSpec, ...], per_h: Callable[[FlowSpec], float]
) -> tuple[FlowSpec, ...]:
    """The flows with each TOML flow's density replaced; demand flows as they are."""
    return tuple(f if f.from_demand else replace(f, per_h=per_h(f)) for f in flows)


def _check_history(label: str, delay: int, mode: DelayMode, losses: int) -> None:
    """Drop mode solves the shield for ``delay + losses``: the scenario's own delay
    budget must fit the largest shield (:meth:`DelayBudget.check_history`)."""
    DelayBudget.check_history(label, delay, mode.counted_losses(losses))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario.

    Args:
        name_or_path: A bundled scenario name (see :data:`files.SCENARIO_NAMES`)
            or the path of a TOML file (see :func:`sumoshield.data.locate`).

    Raises:
        ConfigError: On any invalid content, or if the file does not exist.
    """
    return read_scenario(locate(name_or_path, "scenarios"), name_or_path)


def read_scenario(path: Path, name_or_path: str | Path | None = None) -> Scenario:
    """Read and validate the scenario file ``path`` (the file :func:`load_scenario`
    found for ``name_or_path``, what the user named).

    Raises:
        ConfigError: On any invalid content, or if the file does not exist.
    """
    if not path.exists() and not path.is_symlink():
        asked = path if name_or_path is None else name_or_path
        raise ConfigError(
            f"Scenario file {path} does not exist, and {str(asked)!r} is not a "
            f"bundled scenario ({', '.join(files.SCENARIO_NAMES)})."
        )
    scenario = parse_scenario(read_toml(path, "Scenario file"), path)
    what = f"Network file (the 'network' of scenario {path.name})"
    check_against_network(scenario, read_network(scenario.network, what))
    return scenario


def parse_scenario(raw: Mapping[str, Any], source: Path) -> Scenario:
    """Validate an already parsed TOML document (see :func:`load_scenario`)."""
    label = f"scenario {source.name}"
    top = _Table(label, "", raw)
    network = _resolve_network(label, source.parent, top.get_str("network"))
    step = top.get_float("step_length_s", 0.001, 1.0, default=0.1)
    period = top.get_float("decision_period_s", 0.001, 10.0, default=0.5)
    ratio = period / step
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ConfigError(
            f"The 'decision_period_s' parameter of {label} must be a whole multiple of "
            f"step_length_s={step}. Got {period} instead."
        )
    duration = top.get_float("duration_s", 0.0, 86400.0)
    begin = top.get_float("begin_s", 0.0, 10 * 86400.0, default=0.0, lo_open=False)
    seed = top.get_int("seed", 0, 2**31 - 1, default=0)
    delay_steps = top.get_int("delay_steps", 0, MAX_DELAY_STEPS, default=0)
    delay_mode = top.get_enum("delay_mode", DelayMode, default=DelayMode.FIXED)
    drop = top.get_float("drop_probability", 0.0, 1.0, default=0.0, lo_open=False)
    losses = top.get_int(
        "max_consecutive_losses", 0, MAX_DELAY_STEPS, default=DEFAULT_MAX_CONSECUTIVE_LOSSES
    )
    _check_history(label, delay_steps, delay_mode, losses)
    shield_raw = top.get_str("shield", default="")
    shield_auto = shield_raw == AUTO_SHIELD
    shield = _resolve_shield(source.parent, shield_raw) if shield_raw and not shield_auto else None
    sensing = top.get_float("sensing_range_m", 1.0, 10000.0, default=DEFAULT_SENSING_RANGE_M)
    pedestrians = top.get_enum(
        "pedestrians", PedestrianAssumption, default=PedestrianAssumption.ROUTE_FOLLOWING
    )
    if "pedestrians" in raw and not shield_auto:
        top.fail(
            "pedestrians",
            'absent unless shield = "auto" (a named shield spec declares it in its [assumptions])',
            raw["pedestrians"],
        )
    right_of_way = top.get_enum("right_of_way", RightOfWay, default=RightOfWay.NONE)
    pedestrian_signals = top.get_enum(
        "pedestrian_signals", PedestrianSignals, default=PedestrianSignals.NOT_ASSUMED
    )
    demand_paths = tuple(source.parent / d for d in top.get_path_list("demand"))
    own_edges = top.get_enum("own_edge_traffic", OwnEdgeTraffic, default=OwnEdgeTraffic.KEEP)
    ego_table = top.get_table("ego")
    demand: Demand | None = None
    picked: PickedEgo | None = None
    ego_id = ego_table.get_optional_str("id")
    if ego_id is not None and not demand_paths:
        ego_table.fail(
            "id", "absent unless the scenario has 'demand' files to pick it from", ego_id
        )
    if demand_paths:
        ego_route = None if ego_id is not None else ego_table.get_str_list("route")
        demand, picked = read_demand(demand_paths, network, ego_id, ego_route, own_edges, label)
    ego = _parse_ego(label, ego_table, picked)
    sumo_options = _parse_sumo_options(label, top)
    flows_raw = top.get_array_of_tables("flows")
    flows = tuple(_parse_flow(label, i, t) for i, t in enumerate(flows_raw))
    ids = [f.id for f in flows]
    for i, fid in enumerate(ids):
        if fid in ids[:i] or fid == EGO_ID or "@" in fid:
            raise ConfigError(
                f"The 'flows[{i}].id' parameter of {label} must be unique, not {EGO_ID!r}, and "
                f"without '@' (which names a stream's later places). Got {fid!r} instead."
            )
    if demand is not None:
        _check_demand_names(label, ids, demand)
        flows += tuple(_stream_flow(s) for s in demand.streams)
    top.finish()
    _check_departures(label, begin, begin + duration, ego, flows)
    return Scenario(
        name=source.stem,
        source=source,
        network=network,
        step_length_s=step,
        decision_period_s=period,
        duration_s=duration,
        seed=seed,
        ego=ego,
        flows=flows,
        delay_steps=delay_steps,
        delay_mode=delay_mode,
        drop_probability=drop,
        shield=shield,
        sensing_range_m=sensing,
        max_consecutive_losses=losses,
        sumo_options=sumo_options,
        demand=demand,
        shield_auto=shield_auto,
        pedestrians=pedestrians,
        begin_s=begin,
        right_of_way=right_of_way,
        pedestrian_signals=pedestrian_signals,
    )


def _check_demand_names(label: str, flow_ids: list[str], demand: Demand) -> None:
    """TOML flows and the demand share one route file: their names must not collide.

    TOML flows name their road users ``<id>.<n>`` and their types ``<id>_type``; the
    ego's type is ``ego_type``; demand streams are called ``demand<k>``.
    """
    streams = {s.id for s in demand.streams}
    prefixes = {uid.rpartition(".")[0] for uid, _ in demand.members} | {
        fid for fid, _ in demand.flow_members
    }
    for i, fid in enumerate(flow_ids):
        if fid in streams or fid in prefixes:
            raise ConfigError(
                f"The 'flows[{i}].id' parameter of {label} must differ from the demand's "
                f"stream names (demand<k>) and from the prefix of every road user id in its "
                f"demand files (SUMO would see two road users of one name). Got {fid!r} instead."
            )
    reserved = {EGO_TYPE, *(f"{fid}_type" for fid in flow_ids)}
    for stream in demand.streams:
        if stream.type.id in reserved:
            raise ConfigError(
                f"The vType {stream.type.id!r} of the {stream.first} is a name the harness "
                f"uses (ego_type, <flow id>_type); rename it ({label})."
            )


def right_of_way_refusal(scenario: Scenario) -> ConfigError | None:
    """Why the scenario's right-of-way assumption cannot hold, or None: some of its
    vehicles' drivers may ignore a foe with right of way (a flow's
    ``ignore_foe_prob``, a vType's ``jmIgnoreFoeProb``, ``jmIgnoreJunctionFoeProb``
    or ``impatience`` above 0), and would not give way to the ego either."""
    if scenario.right_of_way is RightOfWay.NONE:
        return None
    for f in scenario.flows:
        if f.kind is RoadUserKind.VEHICLE and f.ignore_foe_prob > 0:
            who = f"flow {f.id!r}"
            if f.from_demand and scenario.demand is not None:
                stream = next(s for s in scenario.demand.streams if s.id == f.id)
                who = f"vType {stream.type.id!r} of the {stream.first}"
            return ConfigError(
                f'right_of_way = "{scenario.right_of_way.value}" assumes that vehicles give '
                f"way as SUMO's right of way says, but the drivers of {who} may ignore foes "
                f"(ignore_foe_prob, jmIgnoreFoeProb, jmIgnoreJunctionFoeProb or impatience "
                f'above 0; scenario {scenario.source.name}). Use right_of_way = "none".'
            )
    return None


def pedestrian_signals_refusal(scenario: Scenario) -> ConfigError | None:
    """Why ``pedestrian_signals = "obeyed"`` cannot hold, or None: some of the
    demand's walkers may step onto a crossing at red (their vType's
    ``jmDriveAfterRedTime`` is 0 or more; SUMO's striping model reads it)."""
    if scenario.pedestrian_signals is PedestrianSignals.NOT_ASSUMED or scenario.demand is None:
        return None
    for stream in scenario.demand.streams:
        if stream.person and stream.type.may_run_red:
            return ConfigError(
                f'pedestrian_signals = "obeyed" assumes that walkers do not step onto a '
                f"crossing at red, but the vType {stream.type.id!r} of the {stream.first} "
                f"sets jmDriveAfterRedTime (scenario {scenario.source.name}). Use "
                'pedestrian_signals = "not-assumed".'
            )
    return None


AUTO_SHIELD: Final[str] = "auto"
"""``shield = "auto"``: derive the shield spec from the scenario itself."""


def _stream_flow(stream: Stream) -> FlowSpec:
    """A demand stream as the abstraction knows a flow (module :mod:`~sumoshield.sim.demand`)."""
    t = stream.type
    person = stream.person
    return FlowSpec(
        id=stream.id,
        kind=RoadUserKind.PERSON if person else RoadUserKind.VEHICLE,
        route=stream.route,
        per_h=0.0,
        begin_s=stream.begin_s,
        depart_pos_m=stream.depart_pos_lo_m,
        arrival_pos_m=None,
        length_m=t.length_m,
        width_m=t.width_m,
        max_speed_mps=min(t.desired_max_speed_mps, stream.top_speed_mps) if person else
        stream.top_speed_mps,
        speed_factor_max=stream.top_speed_mps / min(t.desired_max_speed_mps, stream.top_speed_mps)
        if person else 1.0,
        speed_dev=0.0,
        accel_mps2=math.inf if person else t.accel_mps2,
        decel_mps2=math.inf if person else t.decel_mps2,
        emergency_decel_mps2=math.inf if person else max(t.decel_mps2, t.emergency_decel_mps2),
        sigma=0.0,
        depart_pos_max_m=stream.depart_pos_hi_m,
        depart_speed_max_mps=None if person else stream.depart_speed_max_mps,
        vclass=t.vclass,
        from_demand=True,
        ignore_foe_prob=1.0 if t.ignores_right_of_way else 0.0,
        lane_speed_factor=None if person else stream.speed_factor_max,
    )  # fmt: skip


def _check_departures(
    label: str, begin_s: float, end_s: float, ego: EgoSpec, flows: tuple[FlowSpec, ...]
) -> None:
    """Everyone departs within the run (a later departure would simulate nothing)."""
    if not begin_s <= ego.depart_s < end_s:
        raise ConfigError(
            f"The 'ego.depart_s' parameter of {label} must be a float in [{begin_s:g}, "
            f"{end_s:g}) (from begin_s, before begin_s + duration_s, or the ego never "
            f"drives). Got {ego.depart_s!r} instead."
        )
    for i, f in enumerate(flows):
        if f.per_h > 0 and not f.from_demand and f.begin_s >= end_s:
            raise ConfigError(
                f"The 'flows[{i}].begin_s' parameter of {label} must be a float in "
                f"[0, {end_s:g}) (before begin_s + duration_s, or the flow never departs). "
                f"Got {f.begin_s!r} instead."
            )


def check_against_network(scenario: Scenario, net: NetworkFacts) -> None:
    """Routes exist and connect, positions lie on their edges.

    The ego's and every vehicle flow's consecutive edges must be connected for
    vehicles; a person flow's edges must have a lane pedestrians may walk on
    (pedestrians walk through crossings and walking areas, not along vehicle
    connections). Departure and arrival positions must lie within the first and
    last edge.
    """
    label = f"scenario {scenario.source.name}"
    network = net.path.name

    def fail(key: str, allowed: str, got: object) -> NoReturn:
        raise ConfigError(
            f"The {key!r} parameter of {label} must be {allowed}. Got {got!r} instead."
        )

    def check_route(key: str, route: tuple[str, ...], vehicle: bool) -> None:
        for edge in route:
            if edge not in net.length_m:
                known = ", ".join(sorted(net.length_m))
                fail(key, f"a list of edges of network {network} ({known})", list(route))
            if not vehicle and edge not in net.pedestrian:
                fail(key, f"a list of edges with a sidewalk in network {network}", list(route))
        if vehicle:
            for a, b in itertools.pairwise(route):
                if b not in net.successors[a]:
                    fail(
                        key,
                        f"a connected route in network {network} (edge {a!r} does not lead "
                        f"to {b!r})",
                        list(route),
                    )

    def check_pos(key: str, pos: float | None, edge: str) -> None:
        length = net.length_m[edge]
        if pos is not None and pos > length:
            fail(key, f"a float in [0, {length:g}] (the length of edge {edge!r})", pos)

    check_route("ego.route", scenario.ego.route, vehicle=True)
    for i, f in enumerate(scenario.flows):
        check_route(f"flows[{i}].route", f.route, vehicle=f.kind is RoadUserKind.VEHICLE)
        check_pos(f"flows[{i}].depart_pos_m", f.depart_pos_m, f.route[0])
        check_pos(f"flows[{i}].arrival_pos_m", f.arrival_pos_m, f.route[-1])


def _resolve_shield(folder: Path, value: str) -> Path:
    """The spec a scenario's ``shield`` names: relative to the scenario's folder, or
    else a bundled spec (``shields/sumo-intersection.toml``; see :func:`locate`)."""
    here = folder / value
    return (here if here.exists() else locate(value, "shields")).resolve()


def _resolve_network(label: str, folder: Path, value: str) -> Path:
    path = files.network_path(value) if value in files.NETWORK_NAMES else folder / value
    if not path.is_file():
        raise ConfigError(
            f"The 'network' parameter of {label} must be a bundled network "
            f"({', '.join(files.NETWORK_NAMES)}) or an existing .net.xml path relative "
            f"to the scenario's folder. Got {value!r} instead."
        )
    return path


def _parse_sumo_options(label: str, top: _Table) -> tuple[str, ...]:
    """The optional ``[sumo]`` table: ``options = ["--fcd-output", "fcd.xml"]``."""
    if "sumo" not in top.raw:
        top.seen.add("sumo")
        return ()
    table = top.get_table("sumo")
    value = table._get("options", (), "a list of strings")
    if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
        table.fail("options", "a list of strings (SUMO options and their values)", value)
    table.finish()
    return check_pass_through(tuple(value), f"'sumo.options' parameter of {label}")


def _parse_ego(label: str, t: _Table, picked: PickedEgo | None = None) -> EgoSpec:
    """The ego from its table; with ``picked`` (``id`` names a demand vehicle) its route,
    departure and vType bounds come from the demand, and the table may override the
    harness's speeds (``max_speed_mps``, ``target_speed_mps``, ``depart_speed_mps``)."""
    if picked is not None:
        for key in ("route", "depart_s", "length_m", "width_m", "accel_mps2", "decel_mps2",
                    "emergency_decel_mps2"):  # fmt: skip
            if key in t.raw:
                t.fail(key, f"absent when ego.id picks vehicle {picked.id!r} from the demand "
                       "(its vType gives it)", t.raw[key])  # fmt: skip
        pt = picked.type
        cap = min(pt.max_speed_mps, 70.0)
        default_top = min(cap, picked.route_speed_mps)
        max_speed = t.get_float("max_speed_mps", 0.0, 70.0, default=default_top)
        ego = EgoSpec(
            route=picked.route,
            depart_s=picked.depart_s,
            depart_speed_mps=t.get_float(
                "depart_speed_mps", 0.0, 70.0, default=min(picked.depart_speed_mps, max_speed),
                lo_open=False,
            ),
            length_m=pt.length_m,
            width_m=pt.width_m,
            max_speed_mps=max_speed,
            accel_mps2=pt.accel_mps2,
            decel_mps2=pt.decel_mps2,
            emergency_decel_mps2=max(pt.decel_mps2, pt.emergency_decel_mps2),
            target_speed_mps=t.get_float(
                "target_speed_mps", 0.0, max_speed, default=min(default_top, max_speed)
            ),
        )  # fmt: skip
        t.finish()
        return ego
    route = t.get_str_list("route")
    max_speed = t.get_float("max_speed_mps", 0.0, 70.0)
    ego = EgoSpec(
        route=route,
        depart_s=t.get_float("depart_s", 0.0, 86400.0, default=0.0, lo_open=False),
        depart_speed_mps=t.get_float("depart_speed_mps", 0.0, 70.0, default=0.0, lo_open=False),
        length_m=t.get_float("length_m", 0.0, 30.0, default=5.0),
        width_m=t.get_float("width_m", 0.0, 5.0, default=1.8),
        max_speed_mps=max_speed,
        accel_mps2=t.get_float("accel_mps2", 0.0, 20.0),
        decel_mps2=t.get_float("decel_mps2", 0.0, 20.0),
        emergency_decel_mps2=t.get_float("emergency_decel_mps2", 0.0, 20.0),
        target_speed_mps=t.get_float("target_speed_mps", 0.0, max_speed),
    )
    if ego.depart_speed_mps > ego.max_speed_mps:
        t.fail("depart_speed_mps", f"a float in [0, {max_speed}]", ego.depart_speed_mps)
    if ego.emergency_decel_mps2 < ego.decel_mps2:
        t.fail(
            "emergency_decel_mps2",
            f"a float >= decel_mps2={ego.decel_mps2}",
            ego.emergency_decel_mps2,
        )
    t.finish()
    return ego


def _parse_flow(label: str, index: int, t: _Table) -> FlowSpec:
    kind = t.get_enum("kind", RoadUserKind)
    is_vehicle = kind is RoadUserKind.VEHICLE
    density_key = "veh_per_h" if is_vehicle else "persons_per_h"
    wrong_key = "persons_per_h" if is_vehicle else "veh_per_h"
    if wrong_key in t.raw:
        t.fail(wrong_key, f"absent for kind {kind.value!r} (use {density_key!r})", t.raw[wrong_key])
    if is_vehicle:
        length = t.get_float("length_m", 0.0, 30.0, default=5.0)
        width = t.get_float("width_m", 0.0, 5.0, default=1.8)
        max_speed = t.get_float("max_speed_mps", 0.0, 70.0)
        accel = t.get_float("accel_mps2", 0.0, 20.0)
        decel = t.get_float("decel_mps2", 0.0, 20.0)
        emergency = t.get_float("emergency_decel_mps2", 0.0, 20.0)
        sigma = t.get_float("sigma", 0.0, 1.0, default=0.5, lo_open=False)
        ignore = t.get_float("ignore_foe_prob", 0.0, 1.0, default=0.0, lo_open=False)
        if emergency < decel:
            t.fail("emergency_decel_mps2", f"a float >= decel_mps2={decel}", emergency)
    else:
        length = t.get_float("length_m", 0.0, 2.0, default=0.21)
        width = t.get_float("width_m", 0.0, 2.0, default=0.48)
        max_speed = t.get_float("max_speed_mps", 0.0, 10.0)
        accel = decel = emergency = math.inf
        sigma = ignore = 0.0
    flow = FlowSpec(
        id=t.get_str("id"),
        kind=kind,
        route=t.get_str_list("route"),
        per_h=t.get_float(density_key, 0.0, MAX_DENSITY_PER_H, lo_open=False),
        begin_s=t.get_float("begin_s", 0.0, 86400.0, default=0.0, lo_open=False),
        depart_pos_m=t.get_optional_float("depart_pos_m", 0.0, 10000.0),
        arrival_pos_m=t.get_optional_float("arrival_pos_m", 0.0, 10000.0),
        length_m=length,
        width_m=width,
        max_speed_mps=max_speed,
        speed_factor_max=t.get_float("speed_factor_max", 1.0, 3.0, default=1.0, lo_open=False),
        speed_factor_min=t.get_float("speed_factor_min", 0.2, 1.0, default=0.2, lo_open=False),
        speed_dev=t.get_float("speed_dev", 0.0, 1.0, default=0.0, lo_open=False),
        accel_mps2=accel,
        decel_mps2=decel,
        emergency_decel_mps2=emergency,
        sigma=sigma,
        ignore_foe_prob=ignore,
    )
    t.finish()
    return flow


def _fmt_interval(lo: float, hi: float, lo_open: bool) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"


def _check_int(label: str, key: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ConfigError(
            f"The {key!r} parameter of {label} must be an int in [{lo}, {hi}]. "
            f"Got {value!r} instead."
        )
    return value


def _check_float(
    label: str, key: str, value: object, lo: float, hi: float, *, lo_open: bool
) -> float:
    ok = (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and (lo < value if lo_open else lo <= value)
        and value <= hi
    )
    if not ok:
        raise ConfigError(
            f"The {key!r} parameter of {label} must be a float in "
            f"{_fmt_interval(lo, hi, lo_open)}. Got {value!r} instead."
        )
    return float(value)  # type: ignore[arg-type]


_MISSING: Final = object()


class _Table:
    """One TOML table being validated; remembers which keys were read."""

    __slots__ = ("label", "prefix", "raw", "seen")

    def __init__(self, label: str, prefix: str, raw: Mapping[str, Any]) -> None:
        self.label = label
        self.prefix = prefix
        self.raw = raw
        self.seen: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self.prefix}{key}"

    def fail(self, key: str, allowed: str, got: object) -> NoReturn:
        raise ConfigError(
            f"The {self._name(key)!r} parameter of {self.label} must be {allowed}. "
            f"Got {got!r} instead."
        )

    def _get(self, key: str, default: object, allowed: str) -> object:
        self.seen.add(key)
        if key in self.raw:
            return self.raw[key]
        if default is _MISSING:
            raise ConfigError(
                f"The {self._name(key)!r} parameter of {self.label} is required ({allowed})."
            )
        return default

    def get_float(
        self,
        key: str,
        lo: float,
        hi: float,
        *,
        default: float | object = _MISSING,
        lo_open: bool = True,
    ) -> float:
        allowed = f"a float in {_fmt_interval(lo, hi, lo_open)}"
        value = self._get(key, default, allowed)
        return _check_float(self.label, self._name(key), value, lo, hi, lo_open=lo_open)

    def get_optional_float(self, key: str, lo: float, hi: float) -> float | None:
        if key not in self.raw:
            self.seen.add(key)
            return None
        return self.get_float(key, lo, hi, lo_open=False)

    def get_int(self, key: str, lo: int, hi: int, *, default: int | object = _MISSING) -> int:
        value = self._get(key, default, f"an int in [{lo}, {hi}]")
        return _check_int(self.label, self._name(key), value, lo, hi)

    def get_str(self, key: str, *, default: str | object = _MISSING) -> str:
        value = self._get(key, default, "a string")
        if not isinstance(value, str):
            self.fail(key, "a string", value)
        assert isinstance(value, str)
        return value

    def get_optional_str(self, key: str) -> str | None:
        if key not in self.raw:
            self.seen.add(key)
            return None
        value = self.get_str(key)
        if not value:
            self.fail(key, "a non-empty string", value)
        return value

    def get_path_list(self, key: str) -> tuple[str, ...]:
        """An optional list of file paths (default empty)."""
        value = self._get(key, [], "a list of file paths")
        if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
            self.fail(key, "a list of file paths relative to the scenario file", value)
        assert isinstance(value, list)
        return tuple(value)

    def get_str_list(self, key: str) -> tuple[str, ...]:
        value = self._get(key, _MISSING, "a non-empty list of edge ids")
        if (
            not isinstance(value, list)
            or not value
            or not all(isinstance(v, str) and v for v in value)
        ):
            self.fail(key, "a non-empty list of edge ids", value)
        assert isinstance(value, list)
        return tuple(value)

    def get_enum(self, key: str, kind: type[_E], *, default: _E | object = _MISSING) -> _E:
        allowed = "one of " + ", ".join(repr(m.value) for m in kind)
        value = self._get(key, default, allowed)
        if isinstance(value, kind):
            return value
        try:
            return kind(value)
        except ValueError:
            self.fail(key, allowed, value)

    def get_table(self, key: str) -> _Table:
        value = self._get(key, _MISSING, "a table")
        if not isinstance(value, Mapping):
            self.fail(key, "a table", value)
        assert isinstance(value, Mapping)
        return _Table(self.label, f"{self._name(key)}.", value)

    def get_array_of_tables(self, key: str) -> list[_Table]:
        value = self._get(key, [], "an array of tables ([[flows]])")
        if not isinstance(value, list) or not all(isinstance(v, Mapping) for v in value):
            self.fail(key, "an array of tables", value)
        assert isinstance(value, list)
        return [_Table(self.label, f"{self._name(key)}[{i}].", v) for i, v in enumerate(value)]

    def finish(self) -> None:
        """Raise on the first key that was never read (unknown or mistyped)."""
        for key in self.raw:
            if key not in self.seen:
                allowed = ", ".join(sorted(self.seen))
                raise ConfigError(
                    f"The {self._name(key)!r} parameter of {self.label} is unknown. "
                    f"Allowed parameters here: {allowed}."
                )
