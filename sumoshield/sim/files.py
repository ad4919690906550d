"""Every bundled file of the SUMO layer, named in one place.

Paths are resolved relative to the repository root, so the package works from a
checkout without any environment variable. Nothing is read at import time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

REPO_ROOT: Final[Path] = Path(__file__).resolve().parents[2]
"""The repository root (the folder holding ``pyproject.toml``)."""

NETWORKS_DIR: Final[Path] = REPO_ROOT / "networks"
SCENARIOS_DIR: Final[Path] = REPO_ROOT / "scenarios"

NETWORK_NAMES: Final[tuple[str, ...]] = ("intersection", "crosswalk")
"""The bundled networks; each lives in ``networks/<name>/<name>.net.xml``."""

SCENARIO_NAMES: Final[tuple[str, ...]] = ("intersection", "crosswalk")
"""The bundled scenarios; each lives in ``scenarios/<name>.toml``."""


def network_dir(name: str) -> Path:
    """Return the folder holding the plain-XML sources of a bundled network."""
    return NETWORKS_DIR / name


def network_path(name: str) -> Path:
    """Return the generated ``.net.xml`` of a bundled network."""
    return NETWORKS_DIR / name / f"{name}.net.xml"


def network_sources(name: str) -> dict[str, Path]:
    """Return the plain-XML sources of a bundled network, by netconvert option.

    Keys are the netconvert options (``node-files``, ``edge-files``,
    ``connection-files``); a connection file is optional.
    """
    folder = network_dir(name)
    sources = {
        "node-files": folder / f"{name}.nod.xml",
        "edge-files": folder / f"{name}.edg.xml",
    }
    connections = folder / f"{name}.con.xml"
    if connections.exists():
        sources["connection-files"] = connections
    return sources


def scenario_path(name: str) -> Path:
    """Return the TOML file of a bundled scenario."""
    return SCENARIOS_DIR / f"{name}.toml"
