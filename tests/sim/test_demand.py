"""Demand from SUMO route files: streams, bounds, the picked ego, refusals (real SUMO)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.abstraction.kinds import auto_spec
from sumoshield.errors import ConfigError
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.loop import RunConfig, bind, run
from sumoshield.shield.artifact import load_artifact
from sumoshield.sim.demand import CLASS_DEFAULTS
from sumoshield.sim.routes import write_routes
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from sumoshield.sim.session import OthersMode, import_libsumo, sumo_options
from sumoshield.sweep.config import GridPoint, point_scenario
from tests.conftest import run_cli

NETGENERATE = Path(sys.executable).parent / "netgenerate"

SCENARIO = """network = "grid.net.xml"
demand = ["traffic.rou.xml"]
duration_s = 200.0
{extra}
[ego]
{ego}
"""

EGO = """route = ["B0B1", "B1B2"]
depart_s = 20.0
max_speed_mps = 20.0
accel_mps2 = 3.0
decel_mps2 = 4.5
emergency_decel_mps2 = 9.0
target_speed_mps = 13.9
"""

ROUTES = """<routes>
    <vType id="slow" speedDev="0" accel="2.0"/>
    <vType id="walker" vClass="pedestrian"/>
    <route id="we" edges="A1B1 B1C1"/>
    <vehicle id="v0" depart="0" route="we"/>
    <vehicle id="v1" depart="1" type="slow" departPos="random"><route edges="C1B1 B1A1"/></vehicle>
    <vehicle id="v2" depart="2" route="we" departSpeed="5"/>
    <vehicle id="own" depart="3"><route edges="A0B0 B0B1"/></vehicle>
    <flow id="f" begin="0" end="100" period="10" route="we"/>
    <person id="p0" depart="0" type="walker"><walk edges="A1B1 B1C1"/></person>
</routes>
"""


TOML_FLOW = """[[flows]]
id = "f"
kind = "vehicle"
route = ["A2B2", "B2C2"]
veh_per_h = 100.0
max_speed_mps = 13.89
accel_mps2 = 2.6
decel_mps2 = 4.5
emergency_decel_mps2 = 9.0
"""


@pytest.fixture(scope="module")
def net(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("demand")
    subprocess.run(
        [str(NETGENERATE), "--grid", "--grid.number", "3", "--grid.length", "150",
         "--default.speed", "13.89", "-j", "priority", "-o", str(folder / "grid.net.xml")],
        check=True, capture_output=True,
    )  # fmt: skip
    return folder / "grid.net.xml"


def scenario_file(
    net: Path, routes: str = ROUTES, extra: str = 'own_edge_traffic = "drop"', ego: str = EGO
) -> Path:
    (net.parent / "traffic.rou.xml").write_text(routes, encoding="utf-8")
    path = net.parent / "my.toml"
    path.write_text(SCENARIO.format(extra=extra, ego=ego), encoding="utf-8")
    return path


def test_class_defaults_are_sumos(tmp_path: Path, net: Path) -> None:
    """The vClass table the bounds rest on is what libsumo fills in."""
    types = "".join(f'<vType id="{c}" vClass="{c}"/>' for c in CLASS_DEFAULTS)
    routes = tmp_path / "types.rou.xml"
    routes.write_text(f"<routes>{types}</routes>", encoding="utf-8")
    ls = import_libsumo()
    ls.start(["sumo", "-n", str(net), "-r", str(routes), "--no-step-log", "--no-warnings"])
    try:
        vt = ls.vehicletype
        for c, d in CLASS_DEFAULTS.items():
            got = (vt.getLength(c), vt.getWidth(c), vt.getMaxSpeed(c), vt.getAccel(c),
                   vt.getDecel(c), vt.getEmergencyDecel(c), vt.getSpeedDeviation(c))  # fmt: skip
            want = (d.length_m, d.width_m, d.max_speed_mps, d.accel_mps2, d.decel_mps2,
                    d.emergency_decel_mps2, d.speed_dev)  # fmt: skip
            assert got == pytest.approx(want), c
    finally:
        ls.close()


def test_streams_group_by_route_and_type(net: Path) -> None:
    s = load_scenario(scenario_file(net))
    assert s.demand is not None
    assert s.demand.dropped == ("own",)
    by_route = {(f.route, f.kind): f for f in s.flows}
    we = by_route[(("A1B1", "B1C1"), RoadUserKind.VEHICLE)]
    # v0, v2 and the flow share route and (default) type: one stream.
    assert {s.demand.stream_of(i) for i in ("v0", "v2", "f.0", "f.17")} == {we.id}
    assert we.top_speed_mps == pytest.approx(2 * 13.89)  # SUMO's default speed factor: up to 2
    # v0 and the flow have no departSpeed: SUMO inserts them at the lane's speed, not 0.
    assert we.depart_speed_max_mps is None
    assert (we.depart_pos_m, we.depart_pos_max_m) == (5.0, 5.0)  # base: front at its length
    slow = by_route[(("C1B1", "B1A1"), RoadUserKind.VEHICLE)]
    assert slow.top_speed_mps == pytest.approx(13.89)  # speedDev 0: exactly the limit
    assert slow.accel_mps2 == 2.0
    assert slow.depart_pos_m == 5.0 and slow.depart_pos_max_m == pytest.approx(150.0, abs=15)
    walker = by_route[(("A1B1", "B1C1"), RoadUserKind.PERSON)]
    assert walker.top_speed_mps == pytest.approx(2 * 5 / 3.6)
    assert s.demand.stream_of("own") is None and s.demand.stream_of("nobody") is None


def test_route_file_caps_every_type(net: Path, tmp_path: Path) -> None:
    """SUMO runs the bounds: each vType's maxSpeed is its streams' top speed."""
    s = load_scenario(scenario_file(net))
    text = write_routes(s, tmp_path / "r.rou.xml").read_text(encoding="utf-8")
    assert re.search(r'<vType id="slow"[^>]*maxSpeed="13.89"', text)
    assert re.search(r'<vType id="DEFAULT_VEHTYPE" maxSpeed="27.78"', text)
    assert 'id="own"' not in text and 'id="v1"' in text


def test_sumo_stays_within_the_stream_bounds(net: Path, tmp_path: Path) -> None:
    """Every demand vehicle's speed over a real run is within its stream's top speed.

    Fails if the speed factor assumed were SUMO's mean ``1.2`` instead of its cut
    at 2 and the cap were not written (mutation checked by hand; see the report).
    """
    routes = "<routes>\n" + "".join(
        f'<flow id="f{i}" begin="0" end="600" period="3" departLane="random">'
        f'<route edges="{r}"/></flow>\n'
        for i, r in enumerate(["A1B1 B1C1", "C1B1 B1A1", "A2B2 B2C2", "C0B0 B0A0"])
    ) + "</routes>\n"  # fmt: skip
    s = load_scenario(scenario_file(net, routes))
    path = write_routes(s, tmp_path / "r.rou.xml")
    top = {f.id: f.top_speed_mps for f in s.flows}
    depart = {f.id: f.depart_speed_max_mps for f in s.flows}
    demand = s.demand
    assert demand is not None
    ls = import_libsumo()
    ls.start(["sumo", *sumo_options(s, path)])
    fastest: dict[str, float] = {}
    inserted: dict[str, float] = {}
    try:
        while ls.simulation.getTime() < 600:
            ls.simulationStep()
            for vid in ls.simulation.getDepartedIDList():
                sid = demand.stream_of(vid)
                if sid is not None:
                    inserted[sid] = max(inserted.get(sid, 0.0), ls.vehicle.getSpeed(vid))
            for vid in ls.vehicle.getIDList():
                sid = demand.stream_of(vid)
                if sid is not None:
                    fastest[sid] = max(fastest.get(sid, 0.0), ls.vehicle.getSpeed(vid))
    finally:
        ls.close()
    assert len(fastest) == 4
    # Insertion speeds within the bound the phantoms use (unset departSpeed: any speed;
    # SUMO does insert these above 0, so a bound of 0 would fail here).
    for sid, v in inserted.items():
        bound = depart[sid]
        assert bound is None or v <= bound + 1e-9, (sid, v, bound)
    assert max(inserted.values()) > 0.0
    assert all(v <= top[sid] + 1e-9 for sid, v in fastest.items())
    assert max(fastest.values()) > 1.2 * 13.89  # the bound is needed, not vacuous


TRIPS = """<routes>
    <trip id="t0" depart="0" from="A1B1" to="B1C1"/>
    <trip id="t1" depart="5" from="C1B1" to="B1A1"/>
    <flow id="tf" begin="0" end="60" period="10" from="A1B1" to="B1C1"/>
    <trip id="own" depart="3" from="B0B1" to="B1B2"/>
</routes>
"""


def test_trips_are_routed_once_as_sumo_routes_them(net: Path) -> None:
    """Trips given by their ends get SUMO's own routes (duarouter), cached: the next
    load reads the routed copy; the run drives those routes."""
    path = scenario_file(net, TRIPS, ego='id = "own"\ntarget_speed_mps = 12.0\n')
    s = load_scenario(path)
    assert s.ego.route == ("B0B1", "B1B2")
    assert s.demand is not None
    assert {st.route for st in s.demand.streams} == {("A1B1", "B1C1"), ("C1B1", "B1A1")}
    from sumoshield.shield.artifact import cache_dir

    (copy,) = (cache_dir() / "routes").glob("traffic-*.rou.xml")
    stamp = copy.stat().st_mtime_ns
    load_scenario(path)
    assert copy.stat().st_mtime_ns == stamp  # read, not routed again
    out = run_cli("run", str(path), "--json", "--ego", "sumo")
    assert out.returncode == 0, out.stderr


def test_ego_picked_from_the_demand(net: Path) -> None:
    s = load_scenario(scenario_file(net, ego='id = "own"\ntarget_speed_mps = 12.0\n'))
    assert s.ego.route == ("A0B0", "B0B1")
    assert (s.ego.depart_s, s.ego.length_m, s.ego.accel_mps2) == (3.0, 5.0, 2.6)
    assert s.ego.max_speed_mps == pytest.approx(13.89)
    assert s.ego.target_speed_mps == 12.0
    assert s.demand is not None and s.demand.stream_of("own") is None


@pytest.mark.parametrize(
    ("routes", "extra", "ego", "message"),
    [
        (ROUTES, 'own_edge_traffic = "refuse"', EGO,
         "The vehicle 'own' in demand file traffic.rou.xml drives on edge B0B1 of the ego's "
         'route, and own_edge_traffic is "refuse" in scenario my.toml; set it to "keep" (the '
         'default) or "drop".'),
        ('<routes><trip id="t" depart="0" from="A1B1" to="nowhere"/></routes>', "", EGO,
         "Demand file traffic.rou.xml has trips without routes, and SUMO's router cannot route "
         "them on network grid.net.xml: Error: "),
        ('<routes><vehicle id="v" depart="0"><route edges="A1B1 B1C1"/><stop lane="B1C1_0"/>'
         "</vehicle></routes>", "", EGO,
         "The child of vehicle 'v' in demand file traffic.rou.xml must be a <route> or <param> "
         "(stops are not modelled). Got '<stop>' instead."),
        ('<routes><vehicle id="v" depart="0" departPos="middle"><route edges="A1B1 B1C1"/>'
         "</vehicle></routes>", "", EGO,
         "The 'departPos' of vehicle 'v' in demand file traffic.rou.xml must be a number, base, "
         "free, last, random, random_free, splitFront, stop. Got 'middle' instead."),
        # SUMO keeps such a vehicle off its lane's centre line (assumption 19).
        ('<routes><vehicle id="v" depart="0" departPosLat="right"><route edges="A1B1 B1C1"/>'
         "</vehicle></routes>", "", EGO,
         "The 'departPosLat' of vehicle 'v' in demand file traffic.rou.xml must be \"center\" "
         "or 0 (the shield assumes every vehicle on its lane's centre line, docs/soundness.md "
         "assumption 19). Got 'right' instead."),
        ('<routes><vehicle id="v" depart="0" type="bus"><route edges="A1B1 B1C1"/></vehicle>'
         "</routes>", "", EGO,
         "The 'type' of vehicle 'v' in demand file traffic.rou.xml must be a vType defined "
         "before it. Got 'bus' instead."),
        ('<routes><vType id="c" speedFactor="lognorm(1,2)"/></routes>', "", EGO,
         "The 'speedFactor' of vType 'c' in demand file traffic.rou.xml must be a number, "
         "normc(mean,dev,min,max) or uniform(min,max). Got 'lognorm(1,2)' instead."),
        # What SUMO would refuse at start (after the shield's synthesis) is refused at load.
        ('<routes><vType id="c" accel="0"/></routes>', "", EGO,
         "The 'accel' of vType 'c' in demand file traffic.rou.xml must be a number > 0 (SUMO "
         "refuses others). Got '0' instead."),
        ('<routes><vType id="c" vClass="pedestrian" decel="0"/></routes>', "", EGO,
         "The 'decel' of vType 'c' in demand file traffic.rou.xml must be a number > 0 (SUMO "
         "refuses others). Got '0' instead."),
        ('<routes><vType id="c" sigma="1.5"/></routes>', "", EGO,
         "The 'sigma' of vType 'c' in demand file traffic.rou.xml must be a number >= 0 and "
         "<= 1 (SUMO refuses others). Got '1.5' instead."),
        ('<routes><vType id="c" minGap="-0.5"/></routes>', "", EGO,
         "The 'minGap' of vType 'c' in demand file traffic.rou.xml must be a number >= 0 (SUMO "
         "refuses others). Got '-0.5' instead."),
        ('<routes><vType id="c" tau="nan"/></routes>', "", EGO,
         "The 'tau' of vType 'c' in demand file traffic.rou.xml must be a number > 0 (SUMO "
         "refuses others). Got 'nan' instead."),
        ('<routes><vehicle id="v" depart="0" departLane="1"><route edges="A1B1 B1C1"/>'
         "</vehicle></routes>", "", EGO,
         "The 'departLane' of vehicle 'v' in demand file traffic.rou.xml must be a lane index "
         "in [0, 0] of its first edge A1B1 or one of random, free, allowed, best, first, "
         "best_prob. Got '1' instead."),
        ("<routes><interval begin='0'/></routes>", "", EGO,
         "The element in demand file traffic.rou.xml must be one of <vType>, <route>, <vehicle>,"
         " <trip>, <flow>, <person>, <personFlow>. Got '<interval>' instead."),
        ("<routes><vehicle id='v' depart='0'><route edges='A1B1 nowhere'/></vehicle></routes>",
         "", EGO,
         "The route of vehicle 'v' in demand file traffic.rou.xml must be a list of edges of the "
         "scenario's network. Got 'A1B1 nowhere' instead."),
        ("<routes", "", EGO, "Demand file "),
        (ROUTES, 'own_edge_traffic = "drop"', 'id = "nobody"',
         "The 'ego.id' parameter of scenario my.toml must be the id of a <vehicle> or <trip> of "
         "its demand files. Got 'nobody' instead."),
        (ROUTES, 'own_edge_traffic = "drop"', 'id = "own"\nroute = ["A0B0"]',
         "The 'ego.route' parameter of scenario my.toml must be absent when ego.id picks "
         "vehicle 'own' from the demand (its vType gives it). Got ['A0B0'] instead."),
        (ROUTES, 'own_edge_traffic = "drop"\n' + TOML_FLOW, EGO,
         "The 'flows[0].id' parameter of scenario my.toml must differ from the demand's stream "
         "names (demand<k>) and from the prefix of every road user id in its demand files (SUMO "
         "would see two road users of one name). Got 'f' instead."),
        ('<routes><vType id="ego_type"/><vehicle id="v" depart="0" type="ego_type">'
         '<route edges="A1B1 B1C1"/></vehicle></routes>', "", EGO,
         "The vType 'ego_type' of the vehicle 'v' of traffic.rou.xml is a name the harness uses "
         "(ego_type, <flow id>_type); rename it (scenario my.toml)."),
        ('<routes><vehicle id="v" depart="0"><route edges="A1B1 B1C1"/></vehicle>'
         '<vehicle id="w" depart="1"><route edges="A1B1 B1C1"/></vehicle>'
         '<vehicle id="v" depart="2"><route edges="A1B1 B1C1"/></vehicle></routes>', "", EGO,
         "The 'id' of vehicle 'v' in demand file traffic.rou.xml must be unique over the demand "
         "files and not 'ego'. Got 'v' instead."),
        (ROUTES, 'own_edge_traffic = "follow"', EGO,
         "The 'own_edge_traffic' parameter of scenario my.toml must be one of 'keep', 'refuse', "
         "'drop'. Got 'follow' instead."),
    ],
)  # fmt: skip
def test_bad_demand_is_one_line_and_exit_2(
    net: Path, routes: str, extra: str, ego: str, message: str
) -> None:
    path = scenario_file(net, routes, extra, ego)
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_scenario(path)
    out = run_cli("run", str(path), "--json")
    assert out.returncode == 2
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("sumoshield: error: " + message)


def test_auto_shield_covers_both_kinds(net: Path) -> None:
    """Vehicles and pedestrians both crossing the ego: one spec with both grids and
    both assumptions (the composed shield binds one game per kind from it)."""
    path = scenario_file(net, extra='own_edge_traffic = "drop"\nshield = "auto"')
    scenario = load_scenario(path)
    spec = auto_spec(scenario, {RoadUserKind.VEHICLE, RoadUserKind.PERSON})
    assert spec.game == "sumo-vehicles"
    assert spec.assumptions == {"pedestrians": "route-following", "vehicles": "route-following"}
    with pytest.raises(ConfigError, match=re.escape("none cross it")):
        auto_spec(scenario, set())


PEOPLE = """<routes>
    <personFlow id="sn" begin="0" end="180" period="20" departPos="205">
        <walk edges="W2X X2W" arrivalPos="4"/>
    </personFlow>
    <person id="p1" depart="45"><walk edges="E2X X2E"/></person>
    <personFlow id="ns" begin="5" end="180" probability="0.05" departPos="205">
        <walk edges="E2X X2E" arrivalPos="4"/>
    </personFlow>
</routes>
"""

CROSSWALK = """network = "crosswalk"
demand = ["people.rou.xml"]
duration_s = 180.0
delay_steps = 2
shield = "auto"

[ego]
route = ["W2X", "X2E"]
depart_s = 40.0
depart_speed_mps = 10.0
max_speed_mps = 20.0
accel_mps2 = 3.0
decel_mps2 = 4.5
emergency_decel_mps2 = 9.0
target_speed_mps = 13.9
"""


def test_person_demand_gets_an_auto_pedestrian_shield(tmp_path: Path, shield_cache: Path) -> None:
    """Walkers from a route file on the bundled crosswalk: the auto spec is the
    pedestrian game, every walker is tracked, and the shielded ego is never hit."""
    (tmp_path / "people.rou.xml").write_text(PEOPLE, encoding="utf-8")
    path = tmp_path / "cw.toml"
    path.write_text(CROSSWALK, encoding="utf-8")
    base = load_scenario(path)
    results = [run(RunConfig(base.with_overrides(seed=s)), quiet=True) for s in (1, 2)]
    assert [(r.collisions, r.empty_allowed_steps) for r in results] == [(0, 0), (0, 0)]
    assert all(r.road_users_mean > 0 and r.arrived for r in results)
    assert results[0].assumptions == "pedestrians=route-following"
    # The composed shield synthesises nothing; the solved tables of the same spec do.
    assert bind(RunConfig(base), ShieldCache(), quiet=True, composed=False) is not None
    # Its artifact is a certificate for the spec derived from the scenario (verify
    # --spec takes the scenario: an auto spec has no file).
    (artifact,) = (
        a
        for a in shield_cache.glob("sumo-pedestrians-*.npz")
        if load_artifact(a).meta.get("spec_file") == "cw.auto-shield.toml"
    )
    checked = run_cli("verify", str(artifact), "--spec", str(path), "--json")
    assert checked.returncode == 0, checked.stderr
    assert json.loads(checked.stdout)["game"] == "sumo-pedestrians"
    claimed = run_cli("verify", str(artifact))
    assert claimed.returncode == 2 and "pass --spec" in claimed.stderr


def test_a_density_for_demand_only_traffic_is_refused(net: Path) -> None:
    """No density changes a demand file's traffic: saying one is an error, not a no-op."""
    path = scenario_file(net)
    out = run_cli("run", str(path), "--density", "300")
    assert out.returncode == 2
    assert out.stderr.strip() == (
        "sumoshield: error: --density sets the TOML flows' density, but the traffic of "
        "scenario my.toml all comes from its demand files; leave it out."
    )
    sweep = net.parent / "sweep.toml"
    sweep.write_text(
        f'scenarios = ["{path}"]\ndelay_steps = [0]\ndensity_per_h = [300]\n', encoding="utf-8"
    )
    out = run_cli("sweep", str(sweep), "--out", str(net.parent / "out"))
    assert out.returncode == 2
    assert "sets a density for scenario 'my', whose traffic all comes from its demand" in (
        out.stderr
    )
    mixed = scenario_file(
        net, extra='own_edge_traffic = "drop"\n' + TOML_FLOW.replace('"f"', '"g"')
    )
    assert run_cli("run", str(mixed), "--density", "300", "--no-shield", "--json").returncode == 0


def test_a_density_override_sets_the_toml_flows_only(net: Path) -> None:
    """The one density override (the CLI's, the sweep's) leaves demand flows as their
    files say, and refuses a scenario whose traffic is all demand."""
    mixed = load_scenario(
        scenario_file(net, extra='own_edge_traffic = "drop"\n' + TOML_FLOW.replace('"f"', '"g"'))
    )
    denser = mixed.with_overrides(density_per_h=300.0)
    assert [(f.id, f.per_h) for f in denser.flows if not f.from_demand] == [("g", 300.0)]
    assert [f for f in denser.flows if f.from_demand] == [f for f in mixed.flows if f.from_demand]
    point = GridPoint(mixed.name, 0, 300.0, 0, False, InfoModel.EGO_EXACT, OthersMode.SUMO)
    assert point_scenario(mixed, point) == denser.with_overrides(delay=0, seed=0)
    with pytest.raises(ConfigError, match=re.escape(
        "The 'density_per_h' override of scenario my.toml (override) sets the density of its "
        "TOML flows, but all its traffic comes from its demand files; leave it out."
    )):  # fmt: skip
        load_scenario(scenario_file(net)).with_overrides(density_per_h=300.0)


def test_a_vtype_that_ignores_right_of_way_says_so() -> None:
    """jmIgnoreFoeProb, jmIgnoreJunctionFoeProb or impatience above 0: its drivers may
    ignore a foe with right of way (what right_of_way assumptions are refused for)."""
    import xml.etree.ElementTree as ET

    from sumoshield.sim.demand import _type_bounds

    def bounds(attrs: str) -> bool:
        return _type_bounds(
            "f.rou.xml", ET.fromstring(f'<vType id="c" {attrs}/>')
        ).ignores_right_of_way

    assert not bounds("") and not bounds('jmIgnoreFoeProb="0" impatience="0"')
    assert bounds('jmIgnoreFoeProb="0.5"') and bounds('jmIgnoreJunctionFoeProb="1"')
    assert bounds('impatience="0.2"')


def test_a_vtype_that_may_run_red_says_so() -> None:
    """jmDriveAfterRedTime 0 or more: its drivers may pass a red light, and the
    composed shield never holds their streams at red (assumption 11)."""
    import xml.etree.ElementTree as ET

    from sumoshield.sim.demand import _type_bounds

    def runs_red(attrs: str) -> bool:
        return _type_bounds("f.rou.xml", ET.fromstring(f'<vType id="c" {attrs}/>')).may_run_red

    assert not runs_red("") and not runs_red('jmDriveAfterRedTime="-1"')
    assert runs_red('jmDriveAfterRedTime="0"') and runs_red('jmDriveAfterRedTime="2.5"')


def _sumo_takes(net: Path, attrs: str, tmp: Path, vehicle: str = "") -> bool:
    """Whether the sumo binary starts with one vehicle of a vType with ``attrs``."""
    from sumoshield.sim.backend import sumo_binary

    routes = tmp / "t.rou.xml"
    routes.write_text(
        f'<routes><vType id="t" {attrs}/><vehicle id="v" type="t" depart="0" {vehicle}>'
        '<route edges="A1B1 B1C1"/></vehicle></routes>',
        encoding="utf-8",
    )
    done = subprocess.run(
        [str(sumo_binary("sumo")), "-n", str(net), "-r", str(routes), "--end", "1"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    return done.returncode == 0


def test_the_vtype_limits_are_sumos(net: Path, tmp_path: Path) -> None:
    """Each limit the loader holds a vType to is where SUMO itself starts refusing."""
    import math

    from sumoshield.sim.demand import SUMO_TYPE_LIMITS

    for key, (lo, lo_open, hi) in SUMO_TYPE_LIMITS.items():
        edge = f'{key}="{lo:g}"'
        assert _sumo_takes(net, edge, tmp_path) is not lo_open, key
        assert not _sumo_takes(net, f'{key}="{lo - 0.5:g}"', tmp_path), key
        if hi != math.inf:
            assert _sumo_takes(net, f'{key}="{hi:g}"', tmp_path), key
            assert not _sumo_takes(net, f'{key}="{hi + 0.5:g}"', tmp_path), key


def _sumo_takes_vehicle(net: Path, attrs: str, tmp: Path) -> bool:
    return _sumo_takes(net, "", tmp, vehicle=attrs)


def test_the_depart_lanes_are_sumos(net: Path, tmp_path: Path) -> None:
    """The departLane keywords the loader takes are the ones SUMO starts with."""
    from sumoshield.sim.demand import DEPART_LANES

    for value in DEPART_LANES:
        assert _sumo_takes_vehicle(net, f'departLane="{value}"', tmp_path), value
    assert _sumo_takes_vehicle(net, 'departLane="0"', tmp_path)
    assert not _sumo_takes_vehicle(net, 'departLane="1"', tmp_path)  # one lane on A1B1
    assert not _sumo_takes_vehicle(net, 'departLane="random_free"', tmp_path)
