"""Shield specs: parsing, defaults, one-line errors naming file and key."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sumoshield.errors import ConfigError
from sumoshield.games.paper import CarParams
from sumoshield.games.spec import load_spec
from tests.conftest import REPO


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_bundled_specs_use_reference_defaults() -> None:
    spec = load_spec(REPO / "shields" / "paper-intersection.toml")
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
    ],
)
def test_errors(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_spec(write(tmp_path, text))
