"""Artifacts round-trip, and every kind of damage is caught."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from sumoshield.data import DATA_DIR
from sumoshield.errors import ArtifactError
from sumoshield.games.spec import load_spec
from sumoshield.shield.artifact import find_cached, load_artifact, save_artifact
from sumoshield.shield.synth import synthesize
from tests.conftest import another_writer_meanwhile

SPEC = DATA_DIR / "shields" / "paper-gridworld.toml"


@pytest.fixture(scope="module")
def artifact_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    spec = load_spec(SPEC)
    artifact, _ = synthesize(spec, 1)
    return save_artifact(artifact, tmp_path_factory.mktemp("a") / "grid.npz")


def test_round_trip(artifact_file: Path) -> None:
    loaded = load_artifact(artifact_file, {"info_model": "full-state"})
    assert loaded.meta["winning"] == [5100, 58300]
    assert loaded.delays == [0, 1]
    assert loaded.arrays["allowed_1"].shape == (loaded.arrays["robustness"].shape[0], 25)


def test_truncated_file_fails_closed(artifact_file: Path, tmp_path: Path) -> None:
    bad = tmp_path / "cut.npz"
    bad.write_bytes(artifact_file.read_bytes()[: artifact_file.stat().st_size // 2])
    with pytest.raises(ArtifactError, match="corrupt or truncated"):
        load_artifact(bad)


def test_flipped_byte_fails_checksum(artifact_file: Path, tmp_path: Path) -> None:
    loaded = load_artifact(artifact_file)
    arrays = dict(loaded.arrays)
    bad_path = save_artifact(loaded, tmp_path / "bad.npz")
    # Rewrite one array behind the metadata's back.
    arrays["allowed_0"] = arrays["allowed_0"].copy()
    arrays["allowed_0"][0, 0] ^= 1
    with np.load(bad_path, allow_pickle=False) as npz:
        meta = npz["meta"]
    np.savez(bad_path, meta=meta, **arrays)
    with pytest.raises(ArtifactError, match=re.escape("array 'allowed_0' fails its checksum")):
        load_artifact(bad_path)


def test_mismatched_metadata(artifact_file: Path) -> None:
    with pytest.raises(ArtifactError, match=re.escape("was built for info_model='full-state'")):
        load_artifact(artifact_file, {"info_model": "ego-exact"})


def test_not_an_artifact(tmp_path: Path) -> None:
    path = tmp_path / "x.npz"
    np.savez(path, meta=np.frombuffer(b'{"format": "other"}', dtype=np.uint8))
    with pytest.raises(ArtifactError, match="has format 'other'"):
        load_artifact(path)


def test_pickled_payload_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "p.npz"
    np.savez(path, meta=np.array([{"format": "x"}], dtype=object))
    with pytest.raises(ArtifactError):
        load_artifact(path)


def test_two_processes_save_one_artifact_at_once(
    artifact_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two workers that synthesised the same shield save it into the cache at once:
    both succeed, and the file is one whole artifact."""
    target = tmp_path / "cache" / "grid-k1.npz"
    other = another_writer_meanwhile(
        monkeypatch,
        "from pathlib import Path; "
        "from sumoshield.shield.artifact import load_artifact, save_artifact; "
        f"save_artifact(load_artifact(Path({str(artifact_file)!r})), Path({str(target)!r}))",
    )
    save_artifact(load_artifact(artifact_file), target)
    assert other == [0]
    assert load_artifact(target).meta["winning"] == [5100, 58300]
    assert [p.name for p in target.parent.iterdir()] == [target.name]  # no temporary file left


def test_cache_lookup_picks_smallest_cover(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SUMOSHIELD_CACHE", str(tmp_path))
    for k in (1, 3, 5):
        (tmp_path / f"g-{'a' * 16}-full-state-k{k}.npz").touch()
    assert (
        find_cached("g", "a" * 64, "full-state", 2) == tmp_path / f"g-{'a' * 16}-full-state-k3.npz"
    )
    assert find_cached("g", "a" * 64, "full-state", 6) is None
