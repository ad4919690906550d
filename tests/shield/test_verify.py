"""Shields as certificates: synthesised tables pass, forged and foreign ones fail."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sumoshield.abstraction.kinds import load_any_spec as load_spec
from sumoshield.data import DATA_DIR
from sumoshield.errors import ArtifactError
from sumoshield.games.solve import InfoModel, solve_ego_exact, solve_full_state
from sumoshield.games.spec import ShieldSpec
from sumoshield.shield.artifact import ShieldArtifact
from sumoshield.shield.synth import synthesize
from sumoshield.shield.verify import (
    check_structure,
    game_for,
    verify_against_spec,
    verify_artifact,
)
from tests.games.strategies import factored_games, games

SHIELDS = DATA_DIR / "shields"


def _with(artifact: ShieldArtifact, **tables: np.ndarray) -> ShieldArtifact:
    arrays = dict(artifact.arrays)
    arrays.update(tables)
    meta = dict(artifact.meta)
    meta["winning"] = [int(np.count_nonzero(arrays[f"allowed_{k}"])) for k in meta["delays"]]
    return ShieldArtifact(meta, arrays)


@pytest.fixture(scope="module")
def grid() -> tuple[ShieldSpec, ShieldArtifact]:
    spec = load_spec(SHIELDS / "paper-gridworld.toml")
    return spec, synthesize(spec, 2)[0]


@pytest.fixture(scope="module")
def crosswalk() -> tuple[ShieldSpec, ShieldArtifact]:
    spec = load_spec(SHIELDS / "sumo-crosswalk.toml")
    return spec, synthesize(spec, 2, InfoModel.EGO_EXACT)[0]


def test_synthesised_full_state_shield_is_a_certificate(
    grid: tuple[ShieldSpec, ShieldArtifact],
) -> None:
    spec, artifact = grid
    report = verify_against_spec(artifact, spec)
    assert [d.winning for d in report.delays] == [5100, 58300, 684116]
    assert report.info_model is InfoModel.FULL_STATE


def test_synthesised_ego_exact_shield_is_a_certificate(
    crosswalk: tuple[ShieldSpec, ShieldArtifact],
) -> None:
    spec, artifact = crosswalk
    report = verify_against_spec(artifact, spec)
    # The certificate's winning counts are the synthesis's own (the abstraction's
    # golden counts are in tests/games/test_longitudinal.py).
    solved = [int(np.count_nonzero(artifact.arrays[f"allowed_{k}"])) for k in range(3)]
    assert [d.winning for d in report.delays] == solved
    assert solved[0] > solved[1] > solved[2] > 0


def test_forged_allow_everything_is_refused(grid: tuple[ShieldSpec, ShieldArtifact]) -> None:
    spec, artifact = grid
    everything = (1 << len(artifact.meta["labels"])) - 1
    forged = _with(
        artifact,
        **{
            f"allowed_{k}": np.full_like(artifact.arrays[f"allowed_{k}"], everything)
            for k in (0, 1, 2)
        },
    )
    check_structure(forged)  # well-formed: only the certificate check can tell
    with pytest.raises(
        ArtifactError,
        match=re.escape(
            "Shield artifact for paper-gridworld is not a certificate: at delay 0, 2,769 "
            "knowledge states allow action 'UL' into an unsafe state or out of the winning "
            "region (first: state 0, history index 0)."
        ),
    ):
        verify_against_spec(forged, spec)


def test_forged_ego_exact_is_refused(crosswalk: tuple[ShieldSpec, ShieldArtifact]) -> None:
    spec, artifact = crosswalk
    t = artifact.arrays["allowed_2"]
    with pytest.raises(
        ArtifactError,
        match=r"at delay 2, [0-9,]+ knowledge states are winning although unsafe",
    ):
        verify_against_spec(_with(artifact, allowed_2=np.full_like(t, 7)), spec)


def test_one_extra_allowed_action_is_refused(grid: tuple[ShieldSpec, ShieldArtifact]) -> None:
    """A maximally permissive table: any action it leaves out leaves the winning region."""
    spec, artifact = grid
    t = artifact.arrays["allowed_1"].copy()
    everything = (1 << len(artifact.meta["labels"])) - 1
    s, h = np.argwhere((t != 0) & (t != everything))[0]
    missing = int(everything & ~int(t[s, h]))
    t[s, h] |= missing & -missing
    with pytest.raises(ArtifactError, match=re.escape("not a certificate: at delay 1, 1 ")):
        verify_against_spec(_with(artifact, allowed_1=t), spec)


def test_initial_state_must_be_winning(grid: tuple[ShieldSpec, ShieldArtifact]) -> None:
    spec, artifact = grid
    game = game_for(spec, InfoModel.FULL_STATE)
    empty = {f"allowed_{k}": np.zeros_like(artifact.arrays[f"allowed_{k}"]) for k in (0, 1, 2)}
    with pytest.raises(
        ArtifactError, match=re.escape("at delay 0 the initial state 0 is not winning")
    ):
        verify_artifact(_with(artifact, **empty), game)


def test_tables_of_another_spec_are_refused(
    grid: tuple[ShieldSpec, ShieldArtifact], tmp_path: Path
) -> None:
    """Same game, smaller unsafe set (zone 1 m instead of 2 m): its tables are unsound here."""
    spec = load_spec(SHIELDS / "paper-intersection.toml")
    other = tmp_path / "zone1.toml"
    other.write_text('game = "paper-intersection"\n[parameters]\nzone_m = 1\n')
    mine, _ = synthesize(spec, 1)
    theirs, _ = synthesize(load_spec(other), 1)
    foreign = _with(
        mine, allowed_0=theirs.arrays["allowed_0"], allowed_1=theirs.arrays["allowed_1"]
    )
    with pytest.raises(ArtifactError, match=re.escape("is not a certificate: at delay 0, 453 ")):
        verify_against_spec(foreign, spec)
    with pytest.raises(ArtifactError, match=re.escape("was built for spec hash")):
        verify_against_spec(theirs, spec)


def test_tables_of_another_game_fail_on_shape(
    grid: tuple[ShieldSpec, ShieldArtifact], crosswalk: tuple[ShieldSpec, ShieldArtifact]
) -> None:
    _, cross = crosswalk
    spec, _ = grid
    stale = ShieldArtifact(
        {**cross.meta, "game": spec.game, "spec_hash": spec.spec_hash}, cross.arrays
    )
    with pytest.raises(ArtifactError, match=re.escape("but game paper-gridworld has")):
        verify_artifact(stale, game_for(spec, InfoModel.FULL_STATE))


def test_truncated_table_fails_structure(crosswalk: tuple[ShieldSpec, ShieldArtifact]) -> None:
    _, artifact = crosswalk
    cut = _with(artifact, allowed_1=artifact.arrays["allowed_1"][:100])
    with pytest.raises(
        ArtifactError,
        match=re.escape("has table allowed_1 of shape (100, 62); expected (1219, 62)"),
    ):
        check_structure(cut)


def test_delays_must_match_tables(crosswalk: tuple[ShieldSpec, ShieldArtifact]) -> None:
    _, artifact = crosswalk
    renamed = ShieldArtifact({**artifact.meta, "delays": [0, 1, 2, 3, 4]}, artifact.arrays)
    with pytest.raises(
        ArtifactError,
        match=re.escape("holds tables allowed_0, allowed_1, allowed_2 but its metadata lists"),
    ):
        check_structure(renamed)


@settings(max_examples=60, deadline=None)
@given(games(), st.integers(0, 2), st.data())
def test_solver_output_is_a_certificate_and_any_extra_action_breaks_it(
    game: object, max_delay: int, data: st.DataObject
) -> None:
    from sumoshield.games.game import Game

    assert isinstance(game, Game)
    strategies = solve_full_state(game, max_delay)
    arrays = {f"allowed_{s.delay}": s.allowed for s in strategies}
    arrays |= {f"round_succ_{a}": m.astype(np.int32) for a, m in enumerate(game.rounds.succ)}
    arrays["robustness"] = np.zeros(game.n_ctrl, dtype=np.int32)
    meta = {
        "game": game.name,
        "info_model": "full-state",
        "labels": list(game.labels),
        "delays": list(range(max_delay + 1)),
        "heuristic": "robustness",
    }
    artifact = ShieldArtifact(meta, arrays)
    if not all(s.allowed[game.initial].any() for s in strategies):
        with pytest.raises(ArtifactError, match="initial state"):
            verify_artifact(artifact, game)
        return
    verify_artifact(artifact, game)
    # Allowing one more action at a winning knowledge state breaks maximal permissiveness.
    k = data.draw(st.integers(0, max_delay))
    t = arrays[f"allowed_{k}"]
    full = (1 << game.n_labels) - 1
    spots = np.argwhere((t != 0) & (t != full))
    if len(spots):
        s, h = spots[data.draw(st.integers(0, len(spots) - 1))]
        extra = t.copy()
        extra[s, h] = full
        with pytest.raises(ArtifactError, match="not a certificate"):
            verify_artifact(ShieldArtifact(meta, {**arrays, f"allowed_{k}": extra}), game)


@settings(max_examples=60, deadline=None)
@given(factored_games(), st.integers(0, 2))
def test_ego_exact_solver_output_is_a_certificate(game: object, max_delay: int) -> None:
    from sumoshield.games.factored import FactoredGame

    assert isinstance(game, FactoredGame)
    strategies = solve_ego_exact(game, max_delay)
    n = (game.n_ego + 1) * (game.n_other + 1)
    arrays = {f"allowed_{s.delay}": s.allowed for s in strategies}
    arrays |= {
        f"ego_succ_{a}": r.padded(fill=-1).astype(np.int32)
        for a, r in enumerate(game.ego_with_sink())
    }
    arrays["other_succ"] = game.other_with_sink().padded(fill=-1).astype(np.int32)
    arrays["robustness"] = np.zeros(n, dtype=np.int32)
    meta = {
        "game": game.name,
        "info_model": "ego-exact",
        "labels": list(game.labels),
        "delays": list(range(max_delay + 1)),
        "heuristic": "robustness",
    }
    artifact = ShieldArtifact(meta, arrays)
    if all(s.allowed[game.initial] for s in strategies):
        verify_artifact(artifact, game)
    else:
        with pytest.raises(ArtifactError, match="initial state"):
            verify_artifact(artifact, game)


def test_shield_load_with_spec_checks_the_certificate(
    grid: tuple[ShieldSpec, ShieldArtifact], tmp_path: Path
) -> None:
    from sumoshield.shield.artifact import save_artifact
    from sumoshield.shield.shield import Shield

    spec, artifact = grid
    meta = {k: v for k, v in artifact.meta.items() if k != "winning"}
    good = save_artifact(ShieldArtifact(meta, artifact.arrays), tmp_path / "g.npz")
    assert Shield.load(good, spec=spec).max_delay == 2
    t = np.zeros_like(artifact.arrays["allowed_2"])
    bad = save_artifact(
        ShieldArtifact(meta, {**artifact.arrays, "allowed_2": t}), tmp_path / "b.npz"
    )
    assert Shield.load(bad).max_delay == 2  # structure only
    with pytest.raises(ArtifactError, match=re.escape("at delay 2 the initial state 0 is not")):
        Shield.load(bad, spec=spec)
