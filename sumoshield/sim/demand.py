"""Traffic from SUMO route files (``.rou.xml``): road users grouped into streams.

A scenario's ``demand = ["traffic.rou.xml", ...]`` names route files as
``randomTrips.py -r`` or ``duarouter`` write them. Every road user in them ends
up in a *stream*: the road users that share a route and a vehicle type. The
abstraction knows a stream by its route, its kind (vehicle or person) and the
bounds of its type, exactly as it knows a TOML ``[[flows]]`` entry.

What is read (anything else is refused with one line naming the file and the
element): ``<vType>`` (with ``<param>`` children only), ``<route id edges>``,
``<vehicle>``, ``<trip>`` and ``<flow>`` with a route (a ``route`` attribute or a
``<route edges>`` child), ``<person>`` and ``<personFlow>`` whose plan is one
``<walk edges>``. Departures must be numbers. A file with trips given only by
their ends (``from``/``to``) is routed first, once, as SUMO would route them at
insertion (:mod:`sumoshield.sim.trips`: duarouter, the routed copy cached), and
the run loads the routed copy.

Bounds (over-approximating SUMO, written down here and in ``docs/own-network.md``):

* A vType's unset ``length``, ``width``, ``maxSpeed``, ``accel``, ``decel``,
  ``emergencyDecel`` and ``speedDev`` take SUMO's defaults for its ``vClass``
  (:data:`CLASS_DEFAULTS`, checked against libsumo by the tests); an unset
  ``emergencyDecel`` is at least ``decel``.
* Speed factor: SUMO draws it from ``normc(mean, dev * mean, 0.2, 2)``
  (mean ``speedFactor``, default 1; ``dev`` the ``speedDev``, default by class),
  so by default a vehicle may drive up to **twice** the lane's speed limit. The
  largest factor assumed is ``max(2, mean * (1 + 4 dev))`` for a random factor,
  the mean for ``speedDev = 0``, the upper cut of an explicit
  ``normc(m, d, lo, hi)`` or ``uniform(lo, hi)``, and a vehicle's own
  ``speedFactor`` attribute where it has one.
* A stream's top speed is ``min(maxSpeed, factor * fastest lane of its route)``
  (vehicles; internal lanes of the junctions it passes included) or
  ``min(maxSpeed, factor * max(desiredMaxSpeed, walk speeds))`` (persons, whose
  default walking speed is 1.39 m/s), raised to any numeric ``departSpeed``. A
  type's bound is the largest over its streams, and the route file SUMO runs
  carries it as that vType's ``maxSpeed`` (SUMO's hard cap): the bound holds by
  construction, even where SUMO's speed factor semantics differ from the above.
  Implicit types (``DEFAULT_VEHTYPE``, ``DEFAULT_PEDTYPE``) are redefined with it.
* Insertion: ``departPos`` unset or ``base`` puts a vehicle's front at its length;
  a number at that position (negative: from the end of the edge); ``random``,
  ``free``, ``random_free``, ``last``, ``stop`` and ``splitFront`` anywhere on the
  first edge. A person's default is the start of its first edge; ``random``
  anywhere on it. The phantoms for road users not seen yet cover every such
  position (:mod:`sumoshield.abstraction.phantoms`).

Road users whose routes never meet the ego's conflict zones are simply not
tracked. Vehicles driving on an edge of the ego's own route (following,
leading or adjacent traffic) are not modelled by the games: they are refused
with one line naming the file and the vehicle, unless the scenario sets
``own_edge_traffic = "drop"``, which drops them from the demand (counted in
:attr:`Demand.dropped`). Persons may walk along the ego's edges (sidewalks).
"""

from __future__ import annotations

import enum
import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Final, NoReturn

from sumoshield.errors import ConfigError
from sumoshield.inputs import parse_file
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.network import read_net
from sumoshield.sim.trips import routed

_ID: Final = re.compile(r'\bid="([^"]*)"')
"""A road user's id in its XML element (its first ``id`` attribute)."""


class OwnEdgeTraffic(enum.Enum):
    """What to do with demand vehicles that drive on an edge of the ego's route."""

    KEEP = "keep"
    """Keep them (the default): in the ego's lanes they are the car-following
    rule's road users, where they cross or merge into its path a conflict zone's."""
    REFUSE = "refuse"
    """One line naming the file and the vehicle."""
    DROP = "drop"
    """Drop them from the demand the others drive (counted, never silent)."""


@dataclass(frozen=True, slots=True)
class _Class:
    length_m: float
    width_m: float
    max_speed_mps: float
    accel_mps2: float
    decel_mps2: float
    emergency_decel_mps2: float
    speed_dev: float


CLASS_DEFAULTS: Final[dict[str, _Class]] = {
    "passenger": _Class(5.0, 1.8, 55.55555555555556, 2.6, 4.5, 9.0, 0.1),
    "private": _Class(5.0, 1.8, 55.55555555555556, 2.6, 4.5, 9.0, 0.1),
    "taxi": _Class(5.0, 1.8, 55.55555555555556, 2.6, 4.5, 9.0, 0.05),
    "bus": _Class(12.0, 2.5, 27.77777777777778, 1.2, 4.0, 7.0, 0.0),
    "coach": _Class(14.0, 2.6, 27.77777777777778, 2.0, 4.0, 7.0, 0.05),
    "delivery": _Class(6.5, 2.16, 55.55555555555556, 2.6, 4.5, 9.0, 0.05),
    "truck": _Class(7.1, 2.4, 36.11111111111111, 1.3, 4.0, 7.0, 0.05),
    "trailer": _Class(16.5, 2.55, 36.11111111111111, 1.1, 4.0, 7.0, 0.05),
    "emergency": _Class(6.5, 2.16, 55.55555555555556, 2.6, 4.5, 9.0, 0.0),
    "motorcycle": _Class(2.2, 0.9, 55.55555555555556, 6.0, 10.0, 10.0, 0.1),
    "moped": _Class(2.1, 0.78, 16.666666666666668, 1.1, 7.0, 10.0, 0.1),
    "bicycle": _Class(1.6, 0.65, 13.88888888888889, 1.2, 3.0, 7.0, 0.1),
    "pedestrian": _Class(0.215, 0.478, 10.438888888888888, 1.5, 2.0, 5.0, 0.1),
    "evehicle": _Class(5.0, 1.8, 55.55555555555556, 2.6, 4.5, 9.0, 0.1),
    "hov": _Class(5.0, 1.8, 55.55555555555556, 2.6, 4.5, 9.0, 0.1),
    "authority": _Class(5.0, 1.8, 55.55555555555556, 2.6, 4.5, 9.0, 0.0),
    "army": _Class(5.0, 1.8, 55.55555555555556, 2.6, 4.5, 9.0, 0.0),
    "vip": _Class(5.0, 1.8, 55.55555555555556, 2.6, 4.5, 9.0, 0.1),
    "custom1": _Class(5.0, 1.8, 55.55555555555556, 2.6, 4.5, 9.0, 0.1),
    "custom2": _Class(5.0, 1.8, 55.55555555555556, 2.6, 4.5, 9.0, 0.1),
}
"""SUMO 1.28's vType defaults per vehicle class (``tests/sim/test_demand.py`` checks them
against libsumo)."""

PEDESTRIAN_SPEED_MPS: Final[float] = 5.0 / 3.6
"""SUMO's default ``desiredMaxSpeed`` of pedestrians (DEFAULT_PEDESTRIAN_SPEED)."""

DEFAULT_VEHTYPE: Final[str] = "DEFAULT_VEHTYPE"
DEFAULT_PEDTYPE: Final[str] = "DEFAULT_PEDTYPE"

_ANYWHERE: Final[frozenset[str]] = frozenset(
    {"random", "free", "random_free", "last", "stop", "splitFront"}
)
_ROAD_USERS: Final[frozenset[str]] = frozenset({"vehicle", "trip", "flow", "person", "personFlow"})


@dataclass(frozen=True, slots=True)
class TypeBounds:
    """A vType's physical parameters, SUMO's class defaults filled in.

    Attributes:
        id: The vType id.
        vclass: Its vehicle class.
        length_m, width_m: Body size.
        max_speed_mps: SUMO's ``maxSpeed`` as given (or the class default).
        desired_max_speed_mps: ``desiredMaxSpeed`` (persons: their walking speed).
        accel_mps2, decel_mps2, emergency_decel_mps2: Acceleration bounds.
        speed_factor_max: The largest speed factor SUMO may draw (module docstring).
        ignores_right_of_way: Its drivers may ignore a foe with right of way
            (``jmIgnoreFoeProb``, ``jmIgnoreJunctionFoeProb`` or ``impatience``
            above 0): a right-of-way assumption does not hold for them.
        may_run_red: Its drivers may pass a red light (``jmDriveAfterRedTime``
            0 or more): they are never held at red (assumption 11).
    """

    id: str
    vclass: str
    length_m: float
    width_m: float
    max_speed_mps: float
    desired_max_speed_mps: float
    accel_mps2: float
    decel_mps2: float
    emergency_decel_mps2: float
    speed_factor_max: float
    ignores_right_of_way: bool = False
    may_run_red: bool = False


@dataclass(frozen=True, slots=True)
class Stream:
    """Road users of the demand sharing a route and a type.

    Attributes:
        id: Stream id (``demand<k>``), the flow id the abstraction knows it by.
        person: Persons (walking) rather than vehicles.
        route: Edges driven or walked.
        type: The vType.
        first: The first road user's id and file (for messages).
        top_speed_mps: Largest speed (the type's bound, written as its ``maxSpeed``).
        depart_pos_lo_m, depart_pos_hi_m: Where on the first edge its road users'
            fronts can be at insertion (the nearest and the farthest from its start).
        begin_s: Earliest departure.
        depart_speed_max_mps: The fastest insertion speed: a number is that
            speed; None: any speed up to the top speed (``max``, ``desired``,
            ``random``, ..., and unset: SUMO inserts a vehicle without
            ``departSpeed`` at its lane's speed, not at 0; measured on 1.28).
    """

    id: str
    person: bool
    route: tuple[str, ...]
    type: TypeBounds
    first: str
    top_speed_mps: float
    depart_pos_lo_m: float
    depart_pos_hi_m: float
    begin_s: float
    depart_speed_max_mps: float | None = None
    speed_factor_max: float = math.inf
    """Vehicles: the largest speed factor of its type or its vehicles' own
    ``speedFactor``: SUMO drives none faster than a lane's limit times it."""


@dataclass(frozen=True, slots=True)
class PickedEgo:
    """A vehicle of the demand chosen as the ego (``[ego] id = ...``)."""

    id: str
    route: tuple[str, ...]
    depart_s: float
    depart_speed_mps: float
    type: TypeBounds
    route_speed_mps: float
    """The fastest lane speed limit along its route."""


@dataclass(frozen=True, slots=True)
class Demand:
    """The demand files of a scenario, read and grouped into streams.

    Attributes:
        files: The route files read.
        streams: Every stream (the abstraction's flows).
        members: ``(SUMO id, stream id)`` of each explicit road user.
        flow_members: ``(flow id, stream id)`` of each ``<flow>``/``<personFlow>``;
            SUMO names their road users ``<flow id>.<n>``.
        dropped: Vehicles dropped for driving on the ego's edges
            (``own_edge_traffic = "drop"``).
        definitions: vType and route elements SUMO must load first (XML lines).
        timed: ``(departure, XML)`` of every road user left, in file order.
    """

    files: tuple[Path, ...]
    streams: tuple[Stream, ...]
    members: tuple[tuple[str, str], ...]
    flow_members: tuple[tuple[str, str], ...]
    dropped: tuple[str, ...]
    definitions: tuple[str, ...]
    timed: tuple[tuple[float, str], ...]
    _lookup: dict[str, str] = field(default_factory=dict, compare=False, repr=False)

    def schedule(self, begin_s: float = 0.0) -> dict[str, tuple[tuple[float, str], ...]]:
        """Per stream of explicit vehicles or persons only (no ``<flow>`` or
        ``<personFlow>`` among them): ``(depart, SUMO id)`` of each, earliest first,
        leaving out those departing before ``begin_s`` (SUMO does not insert them).
        SUMO inserts a vehicle or person no earlier than its ``depart``: what the
        shield knows of when one may appear."""
        flows = {sid for _, sid in self.flow_members}
        of = dict(self.members)
        out: dict[str, list[tuple[float, str]]] = {}
        for depart, xml in self.timed:
            found = _ID.search(xml)
            sid = of.get(found.group(1)) if found else None
            if found is None or sid is None or sid in flows:
                continue
            if depart >= begin_s:
                out.setdefault(sid, []).append((depart, found.group(1)))
        return {sid: tuple(sorted(v)) for sid, v in out.items()}

    def stream_of(self, sumo_id: str) -> str | None:
        """The stream of a SUMO vehicle or person id (None: not from the demand)."""
        if not self._lookup:
            self._lookup.update({f"flow:{k}": v for k, v in self.flow_members})
            self._lookup.update(self.members)
        found = self._lookup.get(sumo_id)
        if found is None and "." in sumo_id:
            found = self._lookup.get(f"flow:{sumo_id.rpartition('.')[0]}")
        return found


@dataclass(slots=True)
class _User:
    id: str
    file: str
    tag: str
    person: bool
    type: str
    route: tuple[str, ...]
    depart_s: float
    element: ET.Element
    speed_factor: float | None
    depart_speed: float | None
    """A numeric ``departSpeed``; None for a keyword or none (any speed)."""
    walk_speed: float | None


@dataclass(slots=True)
class _Parsed:
    types: dict[str, tuple[ET.Element, TypeBounds]] = field(default_factory=dict)
    routes: dict[str, tuple[str, ...]] = field(default_factory=dict)
    route_elements: list[ET.Element] = field(default_factory=list)
    users: list[_User] = field(default_factory=list)


def _fail(file: str, what: str, allowed: str, got: object) -> NoReturn:
    raise ConfigError(f"The {what} in demand file {file} must be {allowed}. Got {got!r} instead.")


def _float(file: str, what: str, value: str | None, default: float, lo: float = 0.0) -> float:
    if value is None:
        return default
    try:
        x = float(value)
    except ValueError:
        _fail(file, what, f"a number >= {lo:g}", value)
    if not math.isfinite(x) or x < lo:
        _fail(file, what, f"a number >= {lo:g}", value)
    return x


def _speed_factor_max(file: str, what: str, value: str | None, dev: float) -> float:
    """The largest speed factor of a vType's ``speedFactor`` (module docstring)."""
    if value is None:
        return 2.0 if dev > 0 else 1.0
    text = value.replace(" ", "")
    if re.fullmatch(r"[0-9.eE+]+", text) is not None:
        mean = _float(file, what, value, 1.0)
        return mean if dev == 0 else max(2.0, mean * (1 + 4 * dev))
    m = re.fullmatch(r"(normc|uniform)\(([^)]*)\)", text)
    if m is not None:
        args = [_float(file, what, a, 0.0) for a in m.group(2).split(",")]
        if (m.group(1), len(args)) in (("normc", 4), ("uniform", 2)):
            return args[-1]
    _fail(file, what, "a number, normc(mean,dev,min,max) or uniform(min,max)", value)


def _runs_red(file: str, what: str, value: str | None) -> bool:
    """``jmDriveAfterRedTime`` 0 or more (SUMO's default, -1: never)."""
    if value is None:
        return False
    try:
        return float(value) >= 0
    except ValueError:
        _fail(file, f"'jmDriveAfterRedTime' of {what}", "a number (-1: never)", value)


SUMO_TYPE_LIMITS: Final[dict[str, tuple[float, bool, float]]] = {
    # attribute: (lowest, lowest excluded, highest) -- what SUMO refuses at start
    # ("Invalid Car-Following-Model Attribute accel. Must be greater than 0").
    **dict.fromkeys(
        ("accel", "decel", "emergencyDecel", "apparentDecel", "tau", "length", "width",
         "maxSpeed", "desiredMaxSpeed"),
        (0.0, True, math.inf),
    ),
    **dict.fromkeys(("minGap", "speedDev"), (0.0, False, math.inf)),
    "sigma": (0.0, False, 1.0),
}  # fmt: skip
"""vType attributes SUMO checks when it loads the routes, and the values it takes.

Checked when the scenario loads, so a bad value is one line naming the file, the
vType and the range before any shield is synthesised, not SUMO refusing to start
after it."""


def _check_sumo_limits(file: str, el: ET.Element, what: str) -> None:
    for key, (lo, lo_open, hi) in SUMO_TYPE_LIMITS.items():
        value = el.get(key)
        if value is None:
            continue
        top = "" if hi == math.inf else f" and <= {hi:g}"
        allowed = f"a number {'>' if lo_open else '>='} {lo:g}{top} (SUMO refuses others)"
        try:
            x = float(value)
        except ValueError:
            _fail(file, f"{key!r} of {what}", allowed, value)
        if not (math.isfinite(x) and (x > lo if lo_open else x >= lo) and x <= hi):
            _fail(file, f"{key!r} of {what}", allowed, value)


def _type_bounds(file: str, el: ET.Element) -> TypeBounds:
    tid = el.get("id")
    if not tid:
        _fail(file, "'id' of a <vType>", "a non-empty string", tid)
    what = f"vType {tid!r}"
    vclass = el.get("vClass", "passenger")
    if vclass not in CLASS_DEFAULTS:
        _fail(file, f"'vClass' of {what}", f"one of {', '.join(CLASS_DEFAULTS)}", vclass)
    for child in el:
        if child.tag != "param":
            _fail(file, f"child of {what}", "a <param> (car-following children are not read)",
                  f"<{child.tag}>")  # fmt: skip
    _check_sumo_limits(file, el, what)
    d = CLASS_DEFAULTS[vclass]

    def num(key: str, default: float) -> float:
        return _float(file, f"{key!r} of {what}", el.get(key), default)

    decel = num("decel", d.decel_mps2)
    dev = num("speedDev", d.speed_dev)
    desired = PEDESTRIAN_SPEED_MPS if vclass == "pedestrian" else math.inf
    return TypeBounds(
        id=tid,
        vclass=vclass,
        length_m=num("length", d.length_m),
        width_m=num("width", d.width_m),
        max_speed_mps=num("maxSpeed", d.max_speed_mps),
        desired_max_speed_mps=num("desiredMaxSpeed", desired),
        accel_mps2=num("accel", d.accel_mps2),
        decel_mps2=decel,
        emergency_decel_mps2=num("emergencyDecel", max(d.emergency_decel_mps2, decel)),
        speed_factor_max=_speed_factor_max(
            file, f"'speedFactor' of {what}", el.get("speedFactor"), dev
        ),
        ignores_right_of_way=any(
            num(key, 0.0) > 0
            for key in ("jmIgnoreFoeProb", "jmIgnoreJunctionFoeProb", "impatience")
        ),
        may_run_red=_runs_red(file, what, el.get("jmDriveAfterRedTime")),
    )


def _default_type(tid: str) -> TypeBounds:
    el = ET.Element("vType", {"id": tid})
    if tid == DEFAULT_PEDTYPE:
        el.set("vClass", "pedestrian")
    return _type_bounds("(SUMO defaults)", el)


def _edges(file: str, what: str, value: str | None) -> tuple[str, ...]:
    edges = tuple((value or "").split())
    if not edges:
        _fail(file, what, "a non-empty list of edge ids", value)
    return edges


def _route_of(file: str, el: ET.Element, what: str, parsed: _Parsed) -> tuple[str, ...]:
    ref = el.get("route")
    children = [c for c in el if c.tag == "route"]
    if ref is not None:
        if ref not in parsed.routes:
            _fail(file, f"'route' of {what}", "the id of a <route> defined before it", ref)
        return parsed.routes[ref]
    if len(children) == 1:
        return _edges(file, f"'edges' of the route of {what}", children[0].get("edges"))
    if el.get("from") is not None or el.get("to") is not None:
        raise ConfigError(
            f"The {what} in demand file {file} has no route (only 'from'/'to'): SUMO would "
            "route it at insertion. Route the demand first (duarouter, or randomTrips.py -r)."
        )
    _fail(file, f"route of {what}", "a 'route' attribute or one <route edges=...> child", None)


def _walk_of(file: str, el: ET.Element, what: str) -> tuple[tuple[str, ...], float | None]:
    plan = list(el)
    if len(plan) != 1 or plan[0].tag != "walk":
        tags = [f"<{c.tag}>" for c in plan]
        _fail(file, f"plan of {what}", "exactly one <walk edges=...>", " ".join(tags) or None)
    walk = plan[0]
    for key in ("duration", "route", "from", "to", "busStop"):
        if walk.get(key) is not None:
            _fail(file, f"walk of {what}", "a <walk> with 'edges' (no 'duration', 'route', "
                  "'from'/'to' or stops)", f"{key}={walk.get(key)!r}")  # fmt: skip
    speed = walk.get("speed")
    return (
        _edges(file, f"'edges' of the walk of {what}", walk.get("edges")),
        None if speed is None else _float(file, f"'speed' of the walk of {what}", speed, 0.0),
    )


def _read_file(path: Path, parsed: _Parsed, file: str) -> None:
    root = parse_file(path, "Demand file", lambda p: ET.parse(p).getroot(), "a SUMO route file")
    if root.tag not in ("routes", "additional"):
        _fail(file, "root element", "<routes> or <additional>", f"<{root.tag}>")
    for el in root:
        tag = el.tag
        if tag == "vType":
            bounds = _type_bounds(file, el)
            if bounds.id in parsed.types:
                _fail(file, "'id' of a <vType>", "unique over the demand files", bounds.id)
            parsed.types[bounds.id] = (el, bounds)
        elif tag == "route":
            rid = el.get("id")
            if not rid:
                _fail(file, "'id' of a top-level <route>", "a non-empty string", rid)
            parsed.routes[rid] = _edges(file, f"'edges' of route {rid!r}", el.get("edges"))
            parsed.route_elements.append(el)
        elif tag in _ROAD_USERS:
            parsed.users.append(_user(file, el, parsed))
        else:
            allowed = "one of <vType>, <route>, <vehicle>, <trip>, <flow>, <person>, <personFlow>"
            _fail(file, "element", allowed, f"<{tag}>")


def _user(file: str, el: ET.Element, parsed: _Parsed) -> _User:
    tag = el.tag
    uid = el.get("id")
    if not uid:
        _fail(file, f"'id' of a <{tag}>", "a non-empty string", uid)
    what = f"{tag} {uid!r}"
    person = tag in ("person", "personFlow")
    is_flow = tag in ("flow", "personFlow")
    time_key = "begin" if is_flow else "depart"
    depart = _float(file, f"{time_key!r} of {what}", el.get(time_key), 0.0)
    if person:
        route, walk_speed = _walk_of(file, el, what)
    else:
        walk_speed = None
        route = _route_of(file, el, what, parsed)
        lateral = el.get("departPosLat")
        if lateral is not None and lateral not in ("center", "0", "0.0"):
            _fail(file, f"'departPosLat' of {what}",
                  '"center" or 0 (the shield assumes every vehicle on its lane\'s centre '
                  "line, docs/soundness.md assumption 19)", lateral)  # fmt: skip
        for child in el:
            if child.tag not in ("route", "param"):
                _fail(file, f"child of {what}", "a <route> or <param> (stops are not modelled)",
                      f"<{child.tag}>")  # fmt: skip
    vtype = el.get("type", DEFAULT_PEDTYPE if person else DEFAULT_VEHTYPE)
    if vtype not in parsed.types and vtype not in (DEFAULT_VEHTYPE, DEFAULT_PEDTYPE):
        _fail(file, f"'type' of {what}", "a vType defined before it", vtype)
    # Unset is not 0: SUMO 1.28 inserts such a vehicle at its lane's speed (measured),
    # so it counts as any speed, like the keywords.
    speed = el.get("departSpeed", "max")
    numeric_speed = re.fullmatch(r"[0-9.eE+-]+", speed) is not None
    sf = el.get("speedFactor")
    return _User(
        id=uid,
        file=file,
        tag=tag,
        person=person,
        type=vtype,
        route=route,
        depart_s=depart,
        element=el,
        speed_factor=None if sf is None else _float(file, f"'speedFactor' of {what}", sf, 0.0),
        depart_speed=(
            _float(file, f"'departSpeed' of {what}", speed, 0.0) if numeric_speed else None
        ),
        walk_speed=walk_speed,
    )


def _net(path: Path) -> Any:
    """The network, parsed once per content (:func:`sumoshield.sim.network.read_net`)."""
    return read_net(path)


def _check_edges(net: Any, route: tuple[str, ...], file: str, who: str) -> None:
    for eid in route:
        if not net.hasEdge(eid):
            _fail(file, f"route of {who}", "a list of edges of the scenario's network",
                  " ".join(route))  # fmt: skip


def _route_speed(net: Any, route: tuple[str, ...], file: str, who: str) -> float:
    """The fastest lane along a route, junction internal lanes included."""
    _check_edges(net, route, file, who)
    fastest = 0.0
    for eid in route:
        edge = net.getEdge(eid)
        fastest = max([fastest, *(lane.getSpeed() for lane in edge.getLanes())])
        for conn_list in edge.getOutgoing().values():
            for conn in conn_list:
                via = conn.getViaLaneID()
                if via:
                    fastest = max(fastest, net.getLane(via).getSpeed())
    return fastest


DEPART_LANES: Final[tuple[str, ...]] = ("random", "free", "allowed", "best", "first", "best_prob")
"""``departLane`` keywords SUMO 1.28 takes (besides a lane index of the first edge)."""


def _check_depart_lane(user: _User, edge: str, lanes: int) -> None:
    """A ``departLane`` SUMO takes: a keyword, or a lane of the first edge (SUMO refuses
    others when it starts, after the shield is bound)."""
    value = user.element.get("departLane")
    if value is None or value in DEPART_LANES:
        return
    if not (value.isdigit() and int(value) < lanes):
        _fail(
            user.file,
            f"'departLane' of {user.tag} {user.id!r}",
            f"a lane index in [0, {lanes - 1}] of its first edge {edge} or one of "
            + ", ".join(DEPART_LANES),
            value,
        )


def _insertion(user: _User, bounds: TypeBounds, edge_length_m: float) -> tuple[float, float]:
    """Where a road user's front can be on its first edge at insertion."""
    value = user.element.get("departPos")
    what = f"'departPos' of {user.tag} {user.id!r}"
    if user.person:
        if value is None:
            return 0.0, 0.0
        if value == "random":
            return 0.0, edge_length_m
    else:
        front = min(bounds.length_m, edge_length_m)
        if value is None or value == "base":
            return front, front
        if value in _ANYWHERE:
            return front, edge_length_m
    try:
        pos = float(value)
    except ValueError:
        allowed = (
            "a number or random"
            if user.person
            else "a number, base, " + ", ".join(sorted(_ANYWHERE))
        )
        _fail(user.file, what, allowed, value)
    if pos < 0:
        pos += edge_length_m
    return min(max(pos, 0.0), edge_length_m), min(max(pos, 0.0), edge_length_m)


def read_demand(
    files: Sequence[Path],
    network: Path,
    ego_id: str | None,
    ego_route: tuple[str, ...] | None,
    own_edges: OwnEdgeTraffic,
    scenario_label: str,
) -> tuple[Demand, PickedEgo | None]:
    """:func:`read_demand_files`, once per process for the same files unchanged (a
    run's scenario is loaded several times: by the run, its shield's spec, ...)."""
    stamps = []
    for f in (*files, network):
        try:
            st = Path(f).stat()
            stamps.append((st.st_mtime_ns, st.st_size))
        except OSError:
            stamps.append((-1, -1))
    return _read_unchanged(
        tuple(stamps), tuple(files), network, ego_id, ego_route, own_edges, scenario_label
    )


@lru_cache(maxsize=4)
def _read_unchanged(
    stamps: tuple[tuple[int, int], ...], *args: Any
) -> tuple[Demand, PickedEgo | None]:
    """:func:`read_demand_files` of ``args``, keyed also by the files' ``stamps``
    (modification time and size): an edited file is read again."""
    return read_demand_files(*args)


def read_demand_files(
    files: Sequence[Path],
    network: Path,
    ego_id: str | None,
    ego_route: tuple[str, ...] | None,
    own_edges: OwnEdgeTraffic,
    scenario_label: str,
) -> tuple[Demand, PickedEgo | None]:
    """Read route files into streams; pick the ego from them if ``ego_id`` is given.

    Args:
        files: The route files, in the order SUMO would load them.
        network: The scenario's ``.net.xml``.
        ego_id: A vehicle of the demand to take as the ego (removed from the
            demand), or None when the scenario defines the ego itself.
        ego_route: The scenario's own ego route (when ``ego_id`` is None).
        own_edges: What to do with vehicles on the ego's edges.
        scenario_label: ``scenario my.toml``, for messages.

    Raises:
        ConfigError: One line naming the file and the element on anything not
            understood, unroutable, or driving on the ego's edges (unless dropped).
    """
    parsed = _Parsed()
    for path in files:
        _read_file(routed(Path(path), Path(network)), parsed, Path(path).name)
    net = _net(Path(network))
    seen: set[str] = set()
    for u in parsed.users:
        if u.id in seen or u.id == EGO_ID:
            _fail(u.file, f"'id' of {u.tag} {u.id!r}",
                  f"unique over the demand files and not {EGO_ID!r}", u.id)  # fmt: skip
        seen.add(u.id)
    picked = None
    users = parsed.users
    if ego_id is not None:
        found = [u for u in users if u.id == ego_id]
        if not found or found[0].tag not in ("vehicle", "trip"):
            raise ConfigError(
                f"The 'ego.id' parameter of {scenario_label} must be the id of a <vehicle> or "
                f"<trip> of its demand files. Got {ego_id!r} instead."
            )
        ego = found[0]
        users = [u for u in users if u is not ego]
        tb = _bounds_of(ego.type, parsed)
        picked = PickedEgo(
            id=ego.id,
            route=ego.route,
            depart_s=ego.depart_s,
            depart_speed_mps=ego.depart_speed or 0.0,
            type=tb,
            route_speed_mps=_route_speed(net, ego.route, ego.file, f"vehicle {ego.id!r}"),
        )
        ego_route = ego.route
    assert ego_route is not None
    own = set(ego_route)
    kept, dropped = [], []
    for u in users:
        shared = sorted(own & set(u.route))
        if u.person or not shared or own_edges is OwnEdgeTraffic.KEEP:
            kept.append(u)
        elif own_edges is OwnEdgeTraffic.DROP:
            dropped.append(u.id)
        else:
            raise ConfigError(
                f"The {u.tag} {u.id!r} in demand file {u.file} drives on edge {shared[0]} of the "
                'ego\'s route, and own_edge_traffic is "refuse" in '
                f'{scenario_label}; set it to "keep" (the default) or "drop".'
            )
    demand = _group(kept, parsed, net, Path(network))
    return replace(demand, files=tuple(Path(f) for f in files), dropped=tuple(dropped)), picked


def _bounds_of(tid: str, parsed: _Parsed) -> TypeBounds:
    if tid in parsed.types:
        return parsed.types[tid][1]
    return _default_type(tid)


def _group(users: list[_User], parsed: _Parsed, net: Any, network: Path) -> Demand:
    """Streams by (route, type); type caps; the XML SUMO runs."""
    keys: dict[tuple[tuple[str, ...], str, bool], list[_User]] = {}
    for u in users:
        keys.setdefault((u.route, u.type, u.person), []).append(u)
    tops: dict[str, float] = {}
    per_stream: list[
        tuple[str, list[_User], TypeBounds, float, float, float, float | None, float]
    ] = []
    for k, ((route, tid, person), members) in enumerate(keys.items()):
        tb = _bounds_of(tid, parsed)
        first = members[0]
        factor = max([tb.speed_factor_max, *(u.speed_factor or 0.0 for u in members)])
        if person:
            walk = max([tb.desired_max_speed_mps, *(u.walk_speed or 0.0 for u in members)])
            top = min(tb.max_speed_mps, factor * walk)
            _check_edges(net, route, first.file, f"{first.tag} {first.id!r}")
        else:
            lane = _route_speed(net, route, first.file, f"{first.tag} {first.id!r}")
            top = min(tb.max_speed_mps, factor * lane)
        top = max([top, *(u.depart_speed or 0.0 for u in members)])
        tops[tid] = max(tops.get(tid, 0.0), top)
        length = float(net.getEdge(route[0]).getLength())
        if not person:
            lanes = int(net.getEdge(route[0]).getLaneNumber())
            for u in members:
                _check_depart_lane(u, route[0], lanes)
        spans = [_insertion(u, tb, length) for u in members]
        lo, hi = min(s[0] for s in spans), max(s[1] for s in spans)
        speeds = [u.depart_speed for u in members]
        fastest = None if None in speeds else max(s or 0.0 for s in speeds)
        begin = min(u.depart_s for u in members)
        per_stream.append((f"demand{k}", members, tb, lo, hi, begin, fastest, factor))
    streams = tuple(
        Stream(
            id=sid,
            person=members[0].person,
            route=members[0].route,
            type=tb,
            first=f"{members[0].tag} {members[0].id!r} of {members[0].file}",
            top_speed_mps=tops[tb.id],
            depart_pos_lo_m=lo,
            depart_pos_hi_m=hi,
            begin_s=begin,
            depart_speed_max_mps=fastest,
            speed_factor_max=factor,
        )
        for sid, members, tb, lo, hi, begin, fastest, factor in per_stream
    )
    of = {u.id: sid for sid, members, *_ in per_stream for u in members}
    definitions = []
    for tid, top in tops.items():
        if tid in parsed.types:
            el = _copy(parsed.types[tid][0])
        else:
            el = ET.Element("vType", {"id": tid})
            if tid == DEFAULT_PEDTYPE:
                el.set("vClass", "pedestrian")
        el.set("maxSpeed", repr(top))
        definitions.append(ET.tostring(el, encoding="unicode").strip())
    definitions += [ET.tostring(r, encoding="unicode").strip() for r in parsed.route_elements]
    return Demand(
        files=(),
        streams=streams,
        members=tuple((u.id, of[u.id]) for u in users if u.tag not in ("flow", "personFlow")),
        flow_members=tuple((u.id, of[u.id]) for u in users if u.tag in ("flow", "personFlow")),
        dropped=(),
        definitions=tuple(definitions),
        timed=tuple(
            (u.depart_s, ET.tostring(u.element, encoding="unicode").strip()) for u in users
        ),
    )


def _copy(el: ET.Element) -> ET.Element:
    out = ET.Element(el.tag, dict(el.attrib))
    out.extend(list(el))
    return out
