"""Shield specs: parsing, defaults, one-line errors naming file and key."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sumoshield.abstraction.kinds import load_any_spec as load_spec
from sumoshield.data import DATA_DIR
from sumoshield.errors import ConfigError
from sumoshield.games.paper import CarParams


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_bundled_specs_use_reference_defaults() -> None:
    spec = load_spec(DATA_DIR / "shields" / "paper-intersection.toml")
    assert spec.parameters == CarParams()


def test_override_changes_hash(tmp_path: Path) -> None:
    a = load_spec(write(tmp_path, 'game = "paper-intersection"\n'))
    b = load_spec(write(tmp_path, 'game = "paper-intersection"\n[parameters]\nzone_m = 4\n'))
    assert a.spec_hash != b.spec_hash and b.parameters.zone_m == 4


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('game = "nope"\n', "The 'game' parameter of shield spec s.toml must be one of"),
        ('game = "paper-crosswalk"\ncolour = 1\n', "Unknown key 'colour' in shield spec s.toml"),
        (
            'game = "paper-crosswalk"\n[parameters]\nmax_speed_mps = -3\n',
            "The 'max_speed_mps' parameter of shield spec s.toml must be a int in [1, 60]. "
            "Got -3 instead.",
        ),
        (
            'game = "paper-crosswalk"\n[parameters]\nround_s = "fast"\n',
            "The 'round_s' parameter of shield spec s.toml must be a float. Got 'fast' instead.",
        ),
        (
            'game = "paper-crosswalk"\n[shield]\ninfo_model = "ego-exact"\n',
            "The 'shield.info_model' parameter of shield spec s.toml must be one of full-state.",
        ),
        ('game = "paper-crosswalk"\n[parameters]\nspeed = 1\n', "Unknown key 'parameters.speed'"),
        ("game = [", "Shield spec s.toml is not valid TOML"),
        (
            'game = ["x"]\n',
            "The 'game' parameter of shield spec s.toml must be one of paper-crosswalk, "
            "paper-gridworld, paper-intersection, sumo-crosswalk, sumo-intersection, "
            "sumo-pedestrians, sumo-vehicles. Got ['x'] instead.",
        ),
        (
            'game = "paper-crosswalk"\nshield = 5\n',
            "The 'shield' parameter of shield spec s.toml must be a table. Got 5 instead.",
        ),
        (
            'game = "paper-crosswalk"\nshield = []\n',
            "The 'shield' parameter of shield spec s.toml must be a table. Got [] instead.",
        ),
        (
            'game = "paper-crosswalk"\nparameters = 5\n',
            "The 'parameters' parameter of shield spec s.toml must be a table. Got 5 instead.",
        ),
        (
            'game = "paper-crosswalk"\ndescription = 5\n',
            "The 'description' parameter of shield spec s.toml must be a string. Got 5 instead.",
        ),
        (
            'game = "paper-gridworld"\n[parameters]\nlayout = "nope"\n',
            "Layout file ",
        ),
    ],
)
def test_errors(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_spec(write(tmp_path, text))


def test_non_utf8_spec(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_bytes(b'game = "paper-crosswalk"\n\xe9')
    with pytest.raises(ConfigError, match=re.escape("is not UTF-8 text (byte 0xe9 at offset 25)")):
        load_spec(path)


def test_malformed_layout_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "lay.txt").write_text("5 5 1 0")
    spec = write(tmp_path, 'game = "paper-gridworld"\n[parameters]\nlayout = "lay.txt"\n')
    with pytest.raises(ConfigError, match=re.escape("Layout file lay.txt must be a parkN layout")):
        load_spec(spec).build()


def test_spec_whose_scenario_is_a_directory(tmp_path: Path) -> None:
    spec = write(tmp_path, f'game = "sumo-intersection"\n[parameters]\nscenario = "{tmp_path}"\n')
    with pytest.raises(
        ConfigError,
        match=re.escape(f"Scenario file {tmp_path} is a directory; a file is required."),
    ):
        load_spec(spec)
