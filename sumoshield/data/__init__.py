"""The files bundled with sumoshield: networks, scenarios, shield specs and layouts.

Their source of truth is the repository's top level (``networks/``,
``scenarios/``, ``shields/``, the layout of the design card). The build backend
maps the three folders into the wheel as ``sumoshield/data/<folder>``
(``[tool.hatch.build.targets.wheel.force-include]`` in pyproject.toml), so an
installed wheel runs the bundled scenarios without a checkout.

:data:`DATA_DIR` is the folder holding the three, found in this order:

1. this package's own folder (``sumoshield/data/``), where an installed wheel
   has them;
2. the folder above the ``sumoshield`` package, where a checkout has them. An
   editable install (``uv sync``) imports the package from the checkout and does
   not see the wheel's mapping, so this is where it finds them.

The package must be installed as files on disk (as pip and uv install wheels),
since SUMO reads networks by path; a zipped install is refused.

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

_FOLDER_NAMES: Final[tuple[str, ...]] = ("networks", "scenarios", "shields")
"""The bundled folders, each under :data:`DATA_DIR`."""


def _holds_the_data(folder: Path) -> bool:
    return all((folder / name).is_dir() for name in _FOLDER_NAMES)


def find_data_dir(package: Path) -> Path:
    """The folder holding the bundled folders, for this package's folder ``package``.

    ``package`` itself (an installed wheel), else the folder above the
    ``sumoshield`` package (a checkout, editable install included).

    Raises:
        ConfigError: Neither holds ``networks/``, ``scenarios/`` and ``shields/``.
    """
    checkout = package.parents[1]
    for folder in (package, checkout):
        if _holds_the_data(folder):
            return folder
    raise ConfigError(
        f"sumoshield's bundled data is neither in {package} (an installed wheel) nor in "
        f"{checkout} (a checkout); install the package again."
    )


def _data_dir() -> Path:
    package = resources.files(__name__)
    if not isinstance(package, Path):
        raise ConfigError(
            f"sumoshield's bundled data is not on disk ({package}); install the package "
            "unzipped (pip and uv do)."
        )
    return find_data_dir(package)


DATA_DIR: Final[Path] = _data_dir()
"""The folder holding ``networks/``, ``scenarios/`` and ``shields/``: the package's own
folder in an installed wheel, the repository's top level in a checkout."""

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

    In order: the path as given, if it exists; the same relative path among the
    bundled folders (``scenarios/intersection.toml`` under :data:`DATA_DIR`, in a
    wheel as in a checkout); a bundled name in ``folder``
    (``intersection`` in ``scenarios``). Otherwise the path as given, for its
    reader to report as missing.

    >>> locate("sweep-smoke", "scenarios").name
    'sweep-smoke.toml'
    >>> found = locate("shields/paper-gridworld.toml", "shields")
    >>> found.resolve() == (SHIELDS_DIR / "paper-gridworld.toml").resolve()
    True
    """
    path = Path(name_or_path)
    if path.exists() or path.is_absolute():
        return path
    inside = DATA_DIR / path
    if path.parts[:1] and path.parts[0] in _FOLDER_NAMES and inside.is_file():
        return inside
    named = _FOLDERS[folder] / f"{path}.toml"
    if path.suffix == "" and len(path.parts) == 1 and named.is_file():
        return named
    return path
