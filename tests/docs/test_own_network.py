"""docs/own-network.md, followed as written on networks generated at test time.

The guide's ``sh`` blocks run in order in one shell in an empty folder (with
``uv run`` standing for this test's own environment), after its files (a fenced
block under ``<!-- file: NAME -->``) are written there; guide and test cannot drift.
"""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.scenario import Scenario, load_scenario
from tests.conftest import REPO

GUIDE = REPO / "docs" / "own-network.md"
BLOCK = re.compile(r"(?:<!-- file: (\S+) -->\n)?```(\w+)\n(.*?)```", re.S)


def guide_script(folder: Path) -> str:
    """Write the guide's files into ``folder``; return its shell commands."""
    commands = ["set -euo pipefail"]
    for name, lang, body in BLOCK.findall(GUIDE.read_text(encoding="utf-8")):
        if name:
            (folder / name).write_text(body, encoding="utf-8")
        elif lang == "sh":
            commands.append(body.replace("uv run ", ""))
    return "\n".join(commands)


@pytest.fixture(scope="module")
def followed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("own-network")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    out = subprocess.run(
        ["bash", "-c", guide_script(folder)],
        cwd=folder, env=env, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    return folder


def test_guide_has_commands_and_files() -> None:
    blocks = BLOCK.findall(GUIDE.read_text(encoding="utf-8"))
    assert {n for n, _, _ in blocks if n} == {"types.add.xml", "grid.toml", "spider.toml"}
    assert sum(lang == "sh" for n, lang, _ in blocks if not n) >= 4


@pytest.mark.slow
@pytest.mark.parametrize("name", ["grid", "spider"])
def test_the_guide_gives_a_recording(followed: Path, name: str) -> None:
    rrd = followed / f"{name}.rrd"
    assert rrd.is_file() and rrd.stat().st_size > 10_000


@pytest.mark.slow
@pytest.mark.parametrize("name", ["grid", "spider"])
def test_shielded_runs_of_the_guide_are_safe(followed: Path, name: str) -> None:
    base = load_scenario(followed / f"{name}.toml")
    results = [
        run(RunConfig(departing(base, t).with_overrides(seed=seed)), quiet=True)
        for t in (20.0, 56.0, 100.0, 134.0)
        for seed in (1, 2)
    ]
    assert [(r.collisions, r.empty_allowed_steps) for r in results] == [(0, 0)] * 8
    assert sum(r.arrived for r in results) >= 4


@pytest.mark.slow
def test_the_reckless_ego_alone_is_hit_on_the_guides_grid(followed: Path) -> None:
    """The guide's grid is dangerous: the guarantee above is not vacuous."""
    base = load_scenario(followed / "grid.toml")
    hits = [
        run(RunConfig(departing(base, float(t)), shielded=False), quiet=True).collisions > 0
        for t in range(20, 140, 6)
    ]
    assert sum(hits) >= 1


def departing(base: Scenario, depart_s: float) -> Scenario:
    """The scenario with the ego departing at ``depart_s`` (and 60 s to drive)."""
    ego = dataclasses.replace(base.ego, depart_s=depart_s)
    return dataclasses.replace(base, ego=ego, duration_s=depart_s + 60.0)
