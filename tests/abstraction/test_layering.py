"""The layers depend one way: the game core knows nothing of SUMO, and no cycles."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import REPO

CORE_MODULES = [
    "sumoshield.games.game",
    "sumoshield.games.factored",
    "sumoshield.games.longitudinal",
    "sumoshield.games.paper",
    "sumoshield.games.solve",
    "sumoshield.games.heuristics",
    "sumoshield.games.spec",
    "sumoshield.shield.artifact",
    "sumoshield.shield.shield",
    "sumoshield.shield.synth",
]


def test_game_core_imports_nothing_from_the_sumo_side() -> None:
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for m in CORE_MODULES)
        + "from sumoshield.games.spec import load_spec\n"
        + "load_spec('shields/paper-intersection.toml')\n"
        + "bad = sorted(m for m in sys.modules if m.startswith(('sumoshield.sim', "
        + "'sumoshield.abstraction', 'sumoshield.runtime', 'libsumo', 'sumolib')))\n"
        + "print(bad)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True
    )
    assert out.stdout.strip() == "[]"


def test_import_graph_has_no_upward_arrow_and_no_cycle() -> None:
    out = subprocess.run(
        [sys.executable, "tools/import_graph.py"], capture_output=True, text=True, cwd=REPO
    )
    assert out.returncode == 0, out.stdout
    assert "game core -> SUMO side: none" in out.stdout
    assert "module cycles: none" in out.stdout
