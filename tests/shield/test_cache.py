"""The cache as a cache: bad files are set aside with a message, the next one is used."""

from __future__ import annotations

import json
import os
import re
import stat
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sumoshield.data import DATA_DIR
from sumoshield.errors import ConfigError
from sumoshield.games.solve import InfoModel
from sumoshield.games.spec import ShieldSpec, load_spec
from sumoshield.shield import verify
from sumoshield.shield.artifact import ShieldArtifact, cache_name, load_artifact, save_artifact
from sumoshield.shield.cache import load_cached
from sumoshield.shield.synth import synthesize
from sumoshield.shield.verify import CHECKER_VERSION, memo_path

FULL = InfoModel.FULL_STATE


@pytest.fixture(scope="module")
def spec() -> ShieldSpec:
    return load_spec(DATA_DIR / "shields" / "paper-gridworld.toml")


@pytest.fixture(scope="module")
def artifacts(spec: ShieldSpec) -> dict[int, ShieldArtifact]:
    return {k: synthesize(spec, k)[0] for k in (1, 2)}


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("SUMOSHIELD_CACHE", str(tmp_path))
    return tmp_path


def _put(cache: Path, spec: ShieldSpec, artifact: ShieldArtifact, k: int) -> Path:
    return save_artifact(artifact, cache / cache_name(spec.game, spec.spec_hash, "full-state", k))


def _resave(artifact: ShieldArtifact, **arrays: np.ndarray) -> ShieldArtifact:
    meta = {k: v for k, v in artifact.meta.items() if k not in ("arrays", "format")}
    meta.pop("format_version", None)
    meta.pop("winning", None)
    return ShieldArtifact(meta, {**artifact.arrays, **arrays})


def test_valid_file_is_used(
    cache: Path, spec: ShieldSpec, artifacts: dict[int, ShieldArtifact]
) -> None:
    _put(cache, spec, artifacts[1], 1)
    shield = load_cached(spec, FULL, 1)
    assert shield is not None and shield.max_delay == 1


def test_truncated_file_is_set_aside_for_the_next_valid_one(
    cache: Path,
    spec: ShieldSpec,
    artifacts: dict[int, ShieldArtifact],
    capsys: pytest.CaptureFixture[str],
) -> None:
    cut = _resave(artifacts[1], allowed_1=artifacts[1].arrays["allowed_1"][:10])
    bad = _put(cache, spec, cut, 1)  # checksums recomputed: only the shapes tell
    _put(cache, spec, artifacts[2], 2)
    shield = load_cached(spec, FULL, 1)
    assert shield is not None and shield.max_delay == 2
    assert not bad.exists() and bad.with_name(bad.name + ".bad").exists()
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"sumoshield: set aside a bad cached shield: Shield artifact {bad} ")
    assert f"renamed it to {bad.name}.bad" in err[0]
    assert f"`sumoshield synth {spec.path} --delay 1 --info-model full-state` rebuilds it" in err[0]


def test_renamed_file_is_set_aside(
    cache: Path,
    spec: ShieldSpec,
    artifacts: dict[int, ShieldArtifact],
    capsys: pytest.CaptureFixture[str],
) -> None:
    src = _put(cache, spec, artifacts[1], 1)
    renamed = src.with_name(src.name.replace("-k1.npz", "-k6.npz"))
    src.rename(renamed)
    assert load_cached(spec, FULL, 5) is None
    assert re.search(r"holds delays 0\.\.1, but its name says 0\.\.6", capsys.readouterr().err)
    assert renamed.with_name(renamed.name + ".bad").exists()


def test_forged_file_is_set_aside_unless_verification_is_off(
    cache: Path,
    spec: ShieldSpec,
    artifacts: dict[int, ShieldArtifact],
    capsys: pytest.CaptureFixture[str],
) -> None:
    everything = (1 << len(spec.build().labels)) - 1
    tables = {
        f"allowed_{k}": np.full_like(artifacts[1].arrays[f"allowed_{k}"], everything)
        for k in (0, 1)
    }
    path = _put(cache, spec, _resave(artifacts[1], **tables), 1)
    assert load_cached(spec, FULL, 1, verify=False) is not None  # checksums and shapes pass
    assert load_cached(spec, FULL, 1) is None
    assert "is not a certificate: at delay 0" in capsys.readouterr().err
    assert load_artifact(path.with_name(path.name + ".bad")).meta["game"] == "paper-gridworld"


def test_cache_folder_that_is_a_file(
    tmp_path: Path, spec: ShieldSpec, monkeypatch: pytest.MonkeyPatch
) -> None:
    f = tmp_path / "README.md"
    f.write_text("x")
    monkeypatch.setenv("SUMOSHIELD_CACHE", str(f))
    with pytest.raises(ConfigError, match=re.escape(f"needs {f} to be a folder, but it is a file")):
        load_cached(spec, FULL, 1)


# -- the certificate check, remembered beside the file ---------------------------------


@pytest.fixture
def checks(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Counts the certificate checks that run (``verify_artifact``), keeping them real."""
    calls: list[str] = []
    real = verify.verify_artifact

    def counted(artifact: ShieldArtifact, game: Any, where: str | None = None) -> Any:
        calls.append(str(where))
        return real(artifact, game, where)

    monkeypatch.setattr(verify, "verify_artifact", counted)
    return calls


def _forged(spec: ShieldSpec, artifact: ShieldArtifact) -> ShieldArtifact:
    """The same artifact with every action allowed everywhere: checksums pass, the check not."""
    everything = (1 << len(spec.build().labels)) - 1
    return _resave(
        artifact,
        **{
            f"allowed_{k}": np.full_like(artifact.arrays[f"allowed_{k}"], everything)
            for k in (0, 1)
        },
    )


def test_a_passed_check_is_remembered_and_the_second_load_skips_it(
    cache: Path, spec: ShieldSpec, artifacts: dict[int, ShieldArtifact], checks: list[str]
) -> None:
    path = _put(cache, spec, artifacts[1], 1)
    assert load_cached(spec, FULL, 1) is not None
    assert checks == [str(path)]
    memo = json.loads(memo_path(path).read_text())
    assert memo["checker_version"] == CHECKER_VERSION
    assert memo["content_hash"] == load_artifact(path).content_hash
    assert load_cached(spec, FULL, 1) is not None
    assert checks == [str(path)]  # remembered
    assert load_cached(spec, FULL, 1, verify=False) is not None
    assert [p.name for p in cache.iterdir() if p.name.startswith(".")] == []  # no temporaries


def test_a_modified_artifact_is_checked_again_and_refused(
    cache: Path,
    spec: ShieldSpec,
    artifacts: dict[int, ShieldArtifact],
    checks: list[str],
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = _put(cache, spec, artifacts[1], 1)
    assert load_cached(spec, FULL, 1) is not None
    memo = memo_path(path).read_bytes()
    _put(cache, spec, _forged(spec, artifacts[1]), 1)  # same name, the old memo beside it
    assert memo_path(path).read_bytes() == memo
    assert load_cached(spec, FULL, 1) is None
    assert checks == [str(path), str(path)]
    assert "is not a certificate: at delay 0" in capsys.readouterr().err
    assert not memo_path(path).exists()  # set aside with its file


def test_a_memo_of_another_checker_version_is_ignored(
    cache: Path,
    spec: ShieldSpec,
    artifacts: dict[int, ShieldArtifact],
    checks: list[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    path = _put(cache, spec, artifacts[1], 1)
    assert load_cached(spec, FULL, 1) is not None
    monkeypatch.setattr(verify, "CHECKER_VERSION", CHECKER_VERSION + 1)
    assert load_cached(spec, FULL, 1) is not None
    assert checks == [str(path), str(path)]
    assert json.loads(memo_path(path).read_text())["checker_version"] == CHECKER_VERSION + 1
    assert load_cached(spec, FULL, 1) is not None
    assert len(checks) == 2


@pytest.mark.parametrize("junk", ["{not json", "[]", '{"format": "sumoshield-verified"}'])
def test_a_damaged_memo_means_checking_again(
    cache: Path,
    spec: ShieldSpec,
    artifacts: dict[int, ShieldArtifact],
    checks: list[str],
    junk: str,
) -> None:
    path = _put(cache, spec, artifacts[1], 1)
    memo_path(path).write_text(junk)
    assert load_cached(spec, FULL, 1) is not None
    assert checks == [str(path)]
    assert load_cached(spec, FULL, 1) is not None
    assert checks == [str(path)]  # rewritten as a pass


def test_a_memo_path_that_is_no_file_neither_blocks_nor_fails(
    cache: Path, spec: ShieldSpec, artifacts: dict[int, ShieldArtifact], checks: list[str]
) -> None:
    path = _put(cache, spec, artifacts[1], 1)
    os.mkfifo(memo_path(path))  # opening it for reading without O_NONBLOCK would hang
    assert load_cached(spec, FULL, 1) is not None
    assert load_cached(spec, FULL, 1) is not None
    assert checks == [str(path), str(path)]  # never remembered, never written over
    assert stat.S_ISFIFO(memo_path(path).lstat().st_mode)
