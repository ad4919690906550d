"""Shields on networks generated at test time: multi-lane, with and without traffic lights."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import OthersMode
from tests.conftest import run_cli
from tests.sim.generated import generate, observation_share


@pytest.fixture(scope="module")
def nets(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("generated")


@pytest.mark.parametrize("name", ["grid2", "spider"])
def test_every_crossing_vehicle_reaches_the_shield(name: str, nets: Path) -> None:
    scenario, _ = generate(name, nets)
    # Seed 4: busy on both networks under the flows' own streams (spider seed 1: 126).
    seen, present = observation_share(load_scenario(scenario).with_overrides(seed=4))
    assert present > 200
    assert seen == present


@pytest.mark.parametrize("name", ["grid2", "spider"])
def test_shielded_runs_on_generated_networks_are_safe(name: str, nets: Path) -> None:
    scenario, _ = generate(name, nets)
    base = load_scenario(scenario)
    results = [
        run(RunConfig(base.with_overrides(delay=k, seed=seed), shield_delay=3), quiet=True)
        for k in (0, 3)
        for seed in (1, 2)
    ]
    assert [(r.collisions, r.empty_allowed_steps) for r in results] == [(0, 0)] * 4


@pytest.mark.slow
@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
@pytest.mark.parametrize("name", ["grid2", "spider"])
def test_generated_networks_many_seeds(name: str, others: OthersMode, nets: Path) -> None:
    scenario, _ = generate(name, nets)
    base = load_scenario(scenario)
    results = [
        run(RunConfig(base.with_overrides(delay=k, seed=seed), others=others), quiet=True)
        for k in range(4)
        for seed in range(10, 15)
    ]
    assert sum(r.collisions for r in results) == 0
    assert sum(r.empty_allowed_steps for r in results) == 0


@pytest.mark.parametrize("name", ["grid2", "spider"])
def test_unshielded_runs_on_generated_networks_collide(name: str, nets: Path) -> None:
    """The generated scenarios are dangerous: the guarantee is not vacuous."""
    scenario, _ = generate(name, nets)
    base = load_scenario(scenario).with_overrides(density_scale=1.5)
    hits = sum(
        run(RunConfig(base.with_overrides(seed=s), shielded=False), quiet=True).collisions > 0
        for s in range(8)
    )
    assert hits >= 2


def test_traffic_on_the_egos_own_edges_is_followed(nets: Path) -> None:
    """A flow that drives ahead of the ego on its first edge, then turns across it:
    kept (the car-following rule and a conflict zone), and the run is safe."""
    scenario, _ = generate("grid2", nets)
    text = scenario.read_text(encoding="utf-8").replace('["A1B1", "B1C1"]', '["B0B1", "B1C1"]')
    text = re.sub(r"(?m)^shield = .*$", 'shield = "auto"', text)  # its zones differ now
    path = scenario.with_name("grid2-follow.toml")
    path.write_text(text, encoding="utf-8")
    out = run_cli("run", str(path), "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert (result["collisions"], result["empty_allowed_steps"]) == (0, 0)
