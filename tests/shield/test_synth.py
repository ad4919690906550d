"""Synthesis refuses what does not fit before it builds anything, and says what it does."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sumoshield.abstraction.kinds import load_any_spec as load_spec
from sumoshield.data import DATA_DIR
from sumoshield.errors import ConfigError, MemoryBudgetError
from sumoshield.games.factored import FactoredGame
from sumoshield.games.solve import InfoModel
from sumoshield.games.spec import ShieldSpec
from sumoshield.shield import synth
from sumoshield.shield.artifact import MAX_HORIZON
from sumoshield.shield.synth import synthesize
from tests.conftest import run_cli

GIB = 2**30


def fine_sumo_spec(tmp_path: Path, game: str = "intersection") -> Path:
    """A SUMO spec with 0.1 m and 0.1 m/s cells: about 10^11 knowledge states."""
    text = (DATA_DIR / "shields" / f"sumo-{game}.toml").read_text()
    scenario = (DATA_DIR / "scenarios" / f"{game}.toml").as_posix()
    text = re.sub(r"(?m)^scenario = .*$", f'scenario = "{scenario}"', text)
    text = re.sub(r"(?m)^distance_step_m = .*$", "distance_step_m = 0.1", text)
    text = re.sub(r"(?m)^speed_step_mps = .*$", "speed_step_mps = 0.1", text)
    path = tmp_path / f"fine-{game}.toml"
    path.write_text(text)
    return path


@pytest.fixture
def nothing_is_built(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(self: ShieldSpec) -> None:
        raise AssertionError(f"{self.game} was built before the memory check")

    monkeypatch.setattr(ShieldSpec, "build", refuse)


@pytest.mark.parametrize("model", [InfoModel.EGO_EXACT, InfoModel.FULL_STATE])
@pytest.mark.usefixtures("nothing_is_built")
def test_a_fine_sumo_spec_is_refused_before_anything_is_built(
    tmp_path: Path, model: InfoModel
) -> None:
    spec = load_spec(fine_sumo_spec(tmp_path))
    with pytest.raises(MemoryBudgetError, match=re.escape("--max-memory allows 2.0 GiB")):
        synthesize(spec, 1, model, max_memory_bytes=2 * GIB)


@pytest.mark.usefixtures("nothing_is_built")
def test_a_large_paper_game_is_refused_before_anything_is_built(tmp_path: Path) -> None:
    path = tmp_path / "big.toml"
    path.write_text(
        'game = "paper-crosswalk"\n[parameters]\nmax_distance_m = 1000\nmax_pedestrian = 1000\n'
    )
    with pytest.raises(MemoryBudgetError, match=re.escape("states) up to delay 2 needs about")):
        synthesize(load_spec(path), 2, max_memory_bytes=1 * GIB)


@pytest.mark.parametrize(
    "name",
    [
        "paper-intersection",
        "paper-crosswalk",
        "paper-gridworld",
        "sumo-intersection",
        "sumo-crosswalk",
    ],
)
def test_sizes_known_before_building_match_the_built_games(name: str) -> None:
    spec = load_spec(DATA_DIR / "shields" / f"{name}.toml")
    size = spec.size()
    game = spec.build()
    if isinstance(game, FactoredGame):
        assert size.parts == (game.n_ego, game.n_other)
        assert size.labels == len(game.labels)
    else:
        # Flat games: exact for the crosswalk, an upper bound for the pruned gridworld.
        assert size.n_ctrl >= game.n_ctrl and size.n_env >= game.n_env
        assert size.labels == game.n_labels
        if name == "paper-crosswalk":
            assert (size.n_ctrl, size.n_env) == (game.n_ctrl, game.n_env)


def test_the_fine_spec_is_refused_by_the_cli_in_one_line(tmp_path: Path) -> None:
    proc = run_cli("synth", str(fine_sumo_spec(tmp_path)), "--delay", "1", "--max-memory", "2")
    assert proc.returncode == 2 and proc.stdout == ""
    [line] = proc.stderr.strip().splitlines()
    assert "Ego-exact synthesis of sumo-intersection (" in line and "needs about" in line


def test_synthesis_says_what_it_does_on_stderr(tmp_path: Path) -> None:
    out = tmp_path / "c.npz"
    proc = run_cli(
        "synth", "shields/sumo-crosswalk-full.toml", "--delay", "1", "--json", "--out", str(out)
    )
    assert proc.returncode == 0, proc.stderr
    err = proc.stderr
    assert "full-state model, delays 0..1: building the game" in err
    assert "delay 1:" in err and "heuristics" in err
    size = re.search(r"writing ([\d,.]+) MB to (.*)", err)
    assert size is not None and size.group(2) == str(out)
    assert float(size.group(1).replace(",", "")) == pytest.approx(
        out.stat().st_size / 1e6, rel=0.05
    )


def test_the_default_budget_respects_an_address_space_limit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(synth.resource, "getrlimit", lambda _r: (4 * GIB, 4 * GIB))
    assert synth.default_max_memory_bytes() == min(synth.physical_memory_bytes(), 4 * GIB) * 3 // 4
    inf = synth.resource.RLIM_INFINITY
    monkeypatch.setattr(synth.resource, "getrlimit", lambda _r: (inf, inf))
    assert synth.default_max_memory_bytes() == synth.physical_memory_bytes() * 3 // 4


@pytest.mark.usefixtures("nothing_is_built")
def test_an_artifact_above_the_largest_delay_is_never_built() -> None:
    """Every load would refuse it (the certificate check's limit), so synthesis does too."""
    spec = load_spec(DATA_DIR / "shields" / "paper-intersection.toml")
    msg = f"must be an int in [0, {MAX_HORIZON}]. Got {MAX_HORIZON + 1} instead."
    with pytest.raises(ConfigError, match=re.escape(msg)):
        synthesize(spec, MAX_HORIZON + 1)
