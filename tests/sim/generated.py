"""Networks generated at test time with eclipse-sumo's netgenerate, and scenarios on them.

Written the way a user would: a ``.net.xml``, a scenario TOML naming it with the
ego's route and the crossing flows, and a shield spec naming the scenario.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

from sumoshield.runtime.commitment import CommitmentShield
from sumoshield.runtime.delay import DelayInjector
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import Scenario
from sumoshield.sim.session import SumoSession

NETGENERATE = Path(sys.executable).parent / "netgenerate"
NETCONVERT = Path(sys.executable).parent / "netconvert"

NETWORKS: dict[str, list[str]] = {
    # A 3x3 grid of 150 m blocks, two lanes per direction, traffic lights guessed.
    "grid2": [
        "--grid", "--grid.number", "3", "--grid.length", "150",
        "--default.lanenumber", "2", "--tls.guess", "true", "--default.speed", "13.89",
    ],
    # A five-arm junction, two lanes per direction; netgenerate leaves the centre
    # unregulated (where SUMO detects no junction collisions), so it is made a
    # priority junction afterwards (CENTRE_PATCH).
    "spider": [
        "--spider", "--spider.arm-number", "5", "--spider.circle-number", "1",
        "--spider.space-radius", "120", "--default.lanenumber", "2",
        "--default.speed", "13.89",
    ],
}  # fmt: skip

ROUTES: dict[str, tuple[list[str], list[tuple[str, list[str]]]]] = {
    # The ego crosses the centre south to north; crossing traffic both ways.
    "grid2": (
        ["B0B1", "B1B2"],
        [("west_east", ["A1B1", "B1C1"]), ("east_west", ["C1B1", "B1A1"])],
    ),
    # The ego crosses the centre from the south arm to the north-east arm; one stream
    # crosses it, one turns across it.
    "spider": (
        ["B5A1", "A1B2"],
        [("west_east", ["B4A1", "A1B1"]), ("turning", ["B1A1", "A1B3"])],
    ),
}

VEHICLE = """kind = "vehicle"
veh_per_h = {density}
length_m = 5.0
width_m = 1.8
max_speed_mps = 13.89
speed_factor_max = 1.2
speed_dev = 0.1
accel_mps2 = 2.6
decel_mps2 = 4.5
emergency_decel_mps2 = 9.0
sigma = 0.5
ignore_foe_prob = 1.0
"""


def vehicle_flow(fid: str, route: list[str], per_h: float, ignore_foe_prob: float = 1.0) -> str:
    """A scenario's ``[[flows]]`` block of the generated networks' car traffic."""
    block = f'\n[[flows]]\nid = "{fid}"\nroute = {route!r}\n'.replace("'", '"')
    block += VEHICLE.format(density=per_h)
    return block.replace("ignore_foe_prob = 1.0\n", f"ignore_foe_prob = {ignore_foe_prob}\n")


def grid_scenario(
    network: str,
    duration_s: float,
    depart_s: float,
    extra: str = "",
    route: tuple[str, ...] = ("B0B1", "B1B2"),
) -> str:
    """A scenario on a generated grid up to its flows: the ego crosses B1 from south
    to north, or drives ``route`` (``extra``: more top-level keys, one per line)."""
    edges = ", ".join(f'"{e}"' for e in route)
    return (
        f'network = "{network}"\nduration_s = {duration_s}\n{extra}shield = "auto"\n'
        f"[ego]\nroute = [{edges}]\ndepart_s = {depart_s}\ndepart_speed_mps = 10.0\n"
        "max_speed_mps = 20.0\naccel_mps2 = 3.0\ndecel_mps2 = 4.5\n"
        "emergency_decel_mps2 = 9.0\ntarget_speed_mps = 13.9\n"
    )


def netgenerate(net: Path, *options: str) -> Path:
    """Run netgenerate with ``options``, writing ``net``."""
    subprocess.run([str(NETGENERATE), *options, "-o", str(net)], check=True, capture_output=True)
    return net


PRIORITY_GRID = [
    "--grid", "--grid.number", "3", "--grid.length", "150", "-j", "priority",
    "--default.speed", "13.89",
]  # fmt: skip
"""A 3x3 grid of 150 m blocks, one lane per direction, priority junctions."""

WALKING_GRID = [*PRIORITY_GRID, "--sidewalks.guess", "--crossings.guess"]
"""The same with sidewalks and a crossing over every arm of every junction."""

WALKER_TYPE = '<vType id="DEFAULT_PEDTYPE" vClass="pedestrian" speedFactor="normc(1,0.1,0.7,1.3)"/>'
"""SUMO's default walker type with the bundled walkers' speed factors."""


def write_walkers(
    path: Path, walkers: Iterable[tuple[str, float, float, Sequence[str]]], walker_type: bool = True
) -> Path:
    """A route file of explicit walkers ``(id, depart, departPos, edges)``, in
    departure order, with :data:`WALKER_TYPE` unless ``walker_type`` is False."""
    rows = sorted(
        (depart, f'<person id="{pid}" depart="{depart:.1f}" departPos="{pos}">'
                 f'<walk edges="{" ".join(edges)}"/></person>')
        for pid, depart, pos, edges in walkers
    )  # fmt: skip
    head = [WALKER_TYPE] if walker_type else []
    path.write_text("<routes>\n" + "\n".join([*head, *(xml for _, xml in rows)]) + "\n</routes>\n")
    return path


CENTRE_PATCH = {"spider": '<nodes><node id="A1" type="priority"/></nodes>'}


def generate(
    name: str, folder: Path, density: float = 600.0, ego_depart_s: float = 45.0
) -> tuple[Path, Path]:
    """Generate network ``name`` in ``folder``; return (scenario, shield spec) paths."""
    folder.mkdir(parents=True, exist_ok=True)
    net = folder / f"{name}.net.xml"
    if not net.is_file():
        netgenerate(net, *NETWORKS[name])
        if name in CENTRE_PATCH:
            patch = folder / f"{name}-patch.nod.xml"
            patch.write_text(CENTRE_PATCH[name], encoding="utf-8")
            subprocess.run(
                [str(NETCONVERT), "-s", str(net), "-n", str(patch), "-o", str(net)],
                check=True,
                capture_output=True,
            )
    ego, flows = ROUTES[name]
    scenario = folder / f"{name}.toml"
    spec = folder / f"{name}-shield.toml"
    duration = ego_depart_s + 75.0
    text = f'''network = "{net}"
duration_s = {duration}
delay_steps = 1
shield = "{spec}"
sensing_range_m = 150.0

[ego]
route = {ego!r}
depart_s = {ego_depart_s}
depart_speed_mps = 10.0
max_speed_mps = 20.0
accel_mps2 = 3.0
decel_mps2 = 4.5
emergency_decel_mps2 = 9.0
target_speed_mps = 13.9
'''.replace("'", '"')
    for fid, route in flows:
        text += vehicle_flow(fid, route, density)
    scenario.write_text(text, encoding="utf-8")
    spec.write_text(
        f'game = "sumo-vehicles"\n\n[parameters]\nscenario = "{scenario.name}"\n'
        "max_distance_m = 80.0\nother_max_distance_m = 150.0\n",
        encoding="utf-8",
    )
    return scenario, spec


def observation_share(scenario: Scenario) -> tuple[int, int]:
    """(observed, present): crossing vehicles in the sensing range, per decision step.

    ``present`` counts every vehicle of a flow whose path meets the ego's that SUMO
    has in the network within the sensing range (measured on any lane chain of
    its route, whatever lane it is on); ``observed`` those of them in the snapshot.
    """
    geometry = conflict_geometry(scenario)
    seen = present = 0
    with SumoSession(scenario, geometry=geometry) as sim:
        ls = sim.api
        while sim.time_s < scenario.duration_s and not sim.ego_arrived:
            snap = sim.observe()
            if snap is not None:
                ids = {u.id for u in snap.others}
                for vid in ls.vehicle.getIDList():
                    conflict = geometry.vehicle_conflict(vid.rpartition(".")[0])
                    if conflict is None:
                        continue
                    lane, pos = ls.vehicle.getLaneID(vid), ls.vehicle.getLanePosition(vid)
                    rem = min(r for _, r in conflict.lane_rem)
                    d = conflict.dist_to_zone(lane, pos)
                    if (d if d is not None else rem - pos) <= scenario.sensing_range_m:
                        present += 1
                        seen += vid in ids
            for _ in range(scenario.steps_per_decision):
                sim.step()
    return seen, present


TWO_JUNCTIONS_EGO = ["B0B1", "B1B2", "B2B3"]
"""The ego's route north through B1 and B2 of a 5x5 grid (:func:`two_junctions`)."""

TWICE: dict[str, list[str]] = {
    # East through B1, north on column C, west through B2: it meets the ego at both.
    "twice": ["A1B1", "B1C1", "C1C2", "C2B2", "B2A2"],
    # The same loop the other way: at B2 first.
    "back": ["A2B2", "B2C2", "C2C1", "C1B1", "B1A1"],
}
"""Streams that cross the ego's route at two junctions, 150 m apart."""


def two_junctions(root: Path, per_h: float, grid: list[str] | None = None) -> Path:
    """A scenario on a 5x5 grid (``grid``: netgenerate options, the priority grid's
    by default) whose streams cross the ego's route at B1 and again at B2, SUMO's
    drivers keeping right of way; its TOML path."""
    options = grid or [("5" if o == "3" else o) for o in PRIORITY_GRID]
    netgenerate(root / "g5.net.xml", *options)
    text = (
        f'network = "g5.net.xml"\nduration_s = 120.0\nshield = "auto"\n'
        f"[ego]\nroute = {TWO_JUNCTIONS_EGO!r}\ndepart_s = 20.0\ndepart_speed_mps = 10.0\n"
        "max_speed_mps = 20.0\naccel_mps2 = 3.0\ndecel_mps2 = 4.5\n"
        "emergency_decel_mps2 = 9.0\ntarget_speed_mps = 13.9\n"
    ).replace("'", '"')
    for fid, route in TWICE.items():
        text += vehicle_flow(fid, route, per_h, ignore_foe_prob=0.0)
    path = root / "two_junctions.toml"
    path.write_text(text, encoding="utf-8")
    return path


def decide_while_waiting(
    sim: SumoSession, shield: CommitmentShield, injector: DelayInjector, step: int
) -> int:
    """One decision of ``shield`` on its delayed view of the road users now, the ego
    braking (it waits before its junction, whatever the shield allows): the checks
    of what the shield assumes, held against SUMO, run beside it. Returns the next
    decision's number."""
    sim.set_ego_speed_profile(-4.5)
    snap = sim.observe()
    if snap is None:
        return step
    injector.send(step, snap.others)
    shield.now_s = snap.time_s
    shield.allowed(snap.ego, injector.view(step))
    return step + 1
