"""Where the bundled files are found: the wheel's package data, else the checkout's top level."""

from __future__ import annotations

from pathlib import Path

import pytest

from sumoshield.data import DATA_DIR, SCENARIOS_DIR, find_data_dir, locate
from sumoshield.errors import ConfigError
from tests.conftest import REPO


def _tree(root: Path, *folders: str) -> None:
    for folder in folders:
        (root / folder).mkdir(parents=True)


FOLDERS = ("networks", "scenarios", "shields")


def test_a_checkout_finds_the_top_level_folders() -> None:
    assert DATA_DIR == REPO
    assert SCENARIOS_DIR == REPO / "scenarios"
    assert not (REPO / "sumoshield" / "data" / "scenarios").exists()


def test_the_package_folder_comes_first(tmp_path: Path) -> None:
    package = tmp_path / "sumoshield" / "data"
    _tree(package, *FOLDERS)
    _tree(tmp_path, *FOLDERS)
    assert find_data_dir(package) == package


def test_the_checkout_when_the_package_has_none(tmp_path: Path) -> None:
    package = tmp_path / "sumoshield" / "data"
    _tree(package, "scenarios")  # not all three: not the data
    _tree(tmp_path, *FOLDERS)
    assert find_data_dir(package) == tmp_path


def test_neither_is_refused(tmp_path: Path) -> None:
    package = tmp_path / "sumoshield" / "data"
    _tree(package)
    _tree(tmp_path, "networks", "scenarios")
    with pytest.raises(ConfigError, match="neither in"):
        find_data_dir(package)


def test_locate_from_another_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert locate("intersection", "scenarios") == REPO / "scenarios" / "intersection.toml"
    assert locate("scenarios/sweep-smoke.toml", "scenarios") == REPO / "scenarios/sweep-smoke.toml"
    assert locate("sumo-crosswalk", "shields") == REPO / "shields" / "sumo-crosswalk.toml"
    # Only the bundled folders: the checkout's other files are not bundled data.
    assert locate("pyproject.toml", "scenarios") == Path("pyproject.toml")
    assert locate("nowhere", "scenarios") == Path("nowhere")
