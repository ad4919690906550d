"""Every bundled file of the SUMO layer, named in one place.

The files live at the repository's top level and in the wheel's package data
(:mod:`sumoshield.data` finds them in either), so an installed wheel works
without a checkout. Nothing is read at import time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

from sumoshield.data import NETWORKS_DIR, SCENARIOS_DIR

NETWORK_NAMES: Final[tuple[str, ...]] = ("intersection", "crosswalk", "junction")
"""The bundled networks; each lives in ``networks/<name>/<name>.net.xml``."""

SCENARIO_NAMES: Final[tuple[str, ...]] = (
    "intersection",
    "crosswalk",
    "junction",
    "intersection-following",
)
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
