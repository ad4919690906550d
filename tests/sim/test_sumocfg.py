"""A SUMO configuration as input: ``run CFG.sumocfg --ego-id ID`` and ``scenario``."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import pytest

from sumoshield.errors import ConfigError
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.sumocfg import read_sumocfg, scenario_file
from tests.conftest import another_writer_meanwhile, run_cli
from tests.sim.generated import PRIORITY_GRID, netgenerate

TRIPS = """<routes>
    <vType id="car" speedFactor="normc(1,0.1,0.2,1.2)"/>
    <trip id="we0" type="car" depart="100" from="A1B1" to="B1C1"/>
    <trip id="ew0" type="car" depart="104" from="C1B1" to="B1A1"/>
    <flow id="we" type="car" begin="100" end="300" period="9" from="A1B1" to="B1C1"/>
    <trip id="mine" type="car" depart="110" from="B0B1" to="B1B2"/>
</routes>
"""

CONFIG = """<configuration>
    <input>
        <net-file value="net/g.net.xml"/>
        <route-files value="demand/city.trips.xml"/>
    </input>
    <time>
        <begin value="100"/>
        <end value="300"/>
        <step-length value="0.1"/>
    </time>
    <random_number><seed value="7"/></random_number>
    <output><tripinfo-output value="{tripinfo}"/></output>
    <report><no-step-log value="true"/><verbose value="true"/></report>
    {extra}
</configuration>
"""


def write_config(root: Path, extra: str = "") -> Path:
    cfg = root / "city.sumocfg"
    cfg.write_text(CONFIG.format(tripinfo=root / "trips.xml", extra=extra), encoding="utf-8")
    return cfg


@pytest.fixture(scope="module")
def city(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("city")
    (root / "net").mkdir()
    (root / "demand").mkdir()
    netgenerate(root / "net" / "g.net.xml", *PRIORITY_GRID)
    (root / "demand" / "city.trips.xml").write_text(TRIPS, encoding="utf-8")
    return root


def test_what_a_configuration_says(city: Path) -> None:
    cfg = read_sumocfg(write_config(city))
    assert cfg.network == city / "net" / "g.net.xml"  # relative to the configuration
    assert cfg.demand == (city / "demand" / "city.trips.xml",)
    assert (cfg.begin_s, cfg.end_s, cfg.seed) == (100.0, 300.0, 7)
    assert cfg.outputs == ("--tripinfo-output", str(city / "trips.xml"))
    sc = load_scenario(scenario_file(write_config(city), "mine"))
    assert (sc.name, sc.begin_s, sc.end_s, sc.seed, sc.shield_auto) == ("city", 100, 300, 7, True)
    assert sc.ego.route == ("B0B1", "B1B2") and sc.ego.depart_s == 110.0


def test_two_processes_write_a_configurations_scenario_at_once(
    city: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Another process writes the same cached scenario while this one is writing it:
    both succeed and the file is whole (each writer has a temporary file of its own)."""
    monkeypatch.setenv("SUMOSHIELD_CACHE", str(city / "cache"))
    cfg = write_config(city)
    other = another_writer_meanwhile(
        monkeypatch,
        "import sys; from pathlib import Path; from sumoshield.sim.sumocfg import scenario_file; "
        f"scenario_file(Path({str(cfg)!r}), 'mine')",
    )
    path = scenario_file(cfg, "mine")
    assert other == [0]
    assert load_scenario(path).ego.route == ("B0B1", "B1B2")
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary file left


def test_run_a_configuration_and_write_its_scenario(city: Path, tmp_path: Path) -> None:
    """The run starts at the configuration's begin, drives its routed trips and writes
    its outputs; ``scenario --out`` writes a TOML that runs the same."""
    cfg = write_config(city)
    out = run_cli("run", str(cfg), "--ego-id", "mine", "--ego", "sumo", "--json")
    assert out.returncode == 0, out.stderr
    first = json.loads(out.stdout.strip().splitlines()[-1])
    assert first["arrived"] and first["road_users_mean"] > 0
    assert (city / "trips.xml").is_file()
    toml = tmp_path / "edit" / "city.toml"  # a new folder: made
    bad = run_cli("scenario", str(cfg), "--ego-id", "nobody", "--out", str(toml))
    assert bad.returncode == 2 and not toml.exists()
    out = run_cli("scenario", str(cfg), "--ego-id", "mine", "--out", str(toml))
    assert out.returncode == 0, out.stderr
    raw = tomllib.loads(toml.read_text(encoding="utf-8"))
    assert not Path(raw["network"]).is_absolute()  # relative to the TOML, for editing
    assert (toml.parent / raw["network"]).resolve() == (city / "net" / "g.net.xml").resolve()
    assert raw["begin_s"] == 100.0 and raw["ego"] == {"id": "mine"}
    out = run_cli("run", str(toml), "--ego", "sumo", "--json")
    second = json.loads(out.stdout.strip().splitlines()[-1])
    assert second["ego_travel_time_s"] == first["ego_travel_time_s"]


@pytest.mark.parametrize(
    ("extra", "args", "message"),
    [
        ('<additional-files value="stops.add.xml"/>', ["--ego-id", "mine"],
         "The option 'additional-files' of SUMO configuration city.sumocfg is not honoured"),
        ("", ["--ego-id", "nobody"],
         "--ego-id must be the id of a <vehicle> or <trip> with a numeric depart in the route "
         "files of SUMO configuration city.sumocfg. Got 'nobody' instead."),
        ("", [],
         "--ego-id is required with a SUMO configuration (city.sumocfg): the id of the vehicle "
         "of its route files to drive as the ego."),
        ('<scale value="2"/>', ["--ego-id", "mine"], "option 'scale' of SUMO configuration "
         "city.sumocfg"),
    ],
)  # fmt: skip
def test_what_cannot_be_honoured_is_one_line(
    city: Path, extra: str, args: list[str], message: str
) -> None:
    cfg = write_config(city, extra)
    out = run_cli("run", str(cfg), *args, "--json")
    assert out.returncode == 2
    (line,) = out.stderr.strip().splitlines()
    assert message in line, line


def test_duration_shortens_a_configurations_run(city: Path) -> None:
    """--duration counts from the configuration's begin; one before the ego's
    departure is one line."""
    cfg = write_config(city)
    out = run_cli("run", str(cfg), "--ego-id", "mine", "--duration", "12", "--json")
    assert out.returncode == 0, out.stderr
    row = json.loads(out.stdout.strip().splitlines()[-1])
    assert row["steps"] <= 4 and not row["arrived"]  # 2 s driven, not the run to 300 s
    out = run_cli("run", str(cfg), "--ego-id", "mine", "--duration", "10", "--json")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "sumoshield: error: --duration must be more than 10 s (the ego of scenario city.toml "
        "departs then, after its begin). Got 10 instead."
    ]


def test_a_step_length_the_shield_is_not_sound_for_is_refused(city: Path) -> None:
    cfg = write_config(city)
    cfg.write_text(cfg.read_text().replace('"0.1"', '"0.5"'), encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape("The option 'step-length' of SUMO")):
        read_sumocfg(cfg)


def test_pick_egos_lists_vehicles_that_cross_a_junction(city: Path) -> None:
    """tools/pick_egos.py on a configuration: every n-th routed vehicle or trip of its
    route files (not a flow's: run --ego-id refuses those) with a route of two edges
    or more the ego can drive, in departure order."""
    import subprocess
    import sys

    from tests.conftest import REPO

    cfg = write_config(city)
    out = subprocess.run(
        [sys.executable, "tools/pick_egos.py", str(cfg), "--every", "1", "--count", "3"],
        capture_output=True, text=True, check=True, cwd=REPO,
    )  # fmt: skip
    rows = [line.split("\t") for line in out.stdout.strip().splitlines()]
    assert [r[0] for r in rows] == ["we0", "ew0", "mine"]  # not the flow's we.0
    assert [float(r[1]) for r in rows] == sorted(float(r[1]) for r in rows)
    assert rows[0][2] == "A1B1 B1C1"


def test_measure_city_compares_the_shielded_ego_with_sumos_driver(
    city: Path, tmp_path: Path
) -> None:
    """tools/measure_city.py: one row per way of driving and seed for an ego, in the
    same traffic, and a table with SUMO's driver as the baseline."""
    import json
    import subprocess
    import sys

    from tests.conftest import REPO

    cfg = write_config(city)
    rows = tmp_path / "rows.jsonl"
    out = subprocess.run(
        [sys.executable, "tools/measure_city.py", str(cfg), "--egos", "mine",
         "--seeds", "0", "--delays", "0", "--after", "60", "--out", str(rows)],
        capture_output=True, text=True, check=True, cwd=REPO,
    )  # fmt: skip
    got = [json.loads(line) for line in rows.read_text().splitlines()]
    assert [r["way"] for r in got] == ["priority d0", "no assumption d0", "SUMO's driver",
                                       "reckless"]  # fmt: skip
    assert {r["ego"] for r in got} == {"mine"}
    assert [r["shielded"] for r in got] == [True, True, False, False]
    assert got[0]["assumptions"].endswith("right-of-way:priority")
    table = out.stdout.splitlines()
    assert table[0].startswith("1 egos") and any(
        t.startswith("| SUMO's driver | 1 |") for t in table
    )
