"""The files bundled with sumoshield: networks, scenarios, shield specs and layouts.

They ship inside the package (``sumoshield/data/``) and are found through
:mod:`importlib.resources`, so an installed wheel runs the bundled scenarios
without a checkout. The package must be installed as files on disk (as pip and uv
install wheels), since SUMO reads networks by path; a zipped install is refused.

Command-line arguments and scenario keys that name a file go through
:func:`locate`: a path that exists is taken as it is, otherwise it is looked up
among the bundled files, so ``scenarios/sweep-smoke.toml`` or ``sweep-smoke``
work from any folder.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Final

from sumoshield.errors import ConfigError


def _data_dir() -> Path:
    root = resources.files(__name__)
    if not isinstance(root, Path):
        raise ConfigError(
            f"sumoshield's bundled data is not on disk ({root}); install the package "
            "unzipped (pip and uv do)."
        )
    return root


DATA_DIR: Final[Path] = _data_dir()
"""The folder holding the bundled files."""

NETWORKS_DIR: Final[Path] = DATA_DIR / "networks"
SCENARIOS_DIR: Final[Path] = DATA_DIR / "scenarios"
SHIELDS_DIR: Final[Path] = DATA_DIR / "shields"
LAYOUTS_DIR: Final[Path] = SHIELDS_DIR / "layouts"

_FOLDERS: Final[dict[str, Path]] = {
    "scenarios": SCENARIOS_DIR,
    "shields": SHIELDS_DIR,
}


def bundled_names(folder: str) -> tuple[str, ...]:
    """The names (file stems) of the bundled TOML files in ``scenarios`` or ``shields``."""
    return tuple(sorted(p.stem for p in _FOLDERS[folder].glob("*.toml")))


def locate(name_or_path: str | Path, folder: str) -> Path:
    """The file a user means by ``name_or_path``.

    In order: the path as given, if it exists; the same relative path inside the
    bundled data (``scenarios/intersection.toml``); a bundled name in ``folder``
    (``intersection`` in ``scenarios``). Otherwise the path as given, for its
    reader to report as missing.

    >>> locate("sweep-smoke", "scenarios").name
    'sweep-smoke.toml'
    >>> locate("shields/paper-gridworld.toml", "shields") == SHIELDS_DIR / "paper-gridworld.toml"
    True
    """
    path = Path(name_or_path)
    if path.exists() or path.is_absolute():
        return path
    inside = DATA_DIR / path
    if inside.is_file():
        return inside
    named = _FOLDERS[folder] / f"{path}.toml"
    if path.suffix == "" and len(path.parts) == 1 and named.is_file():
        return named
    return path
