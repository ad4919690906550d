"""Trips without routes, routed once, as SUMO would route them at insertion.

A city demand (``randomTrips.py`` without ``-r``, the RESCO benchmark's files)
gives vehicles only ``from``/``to`` edges; SUMO routes such a trip when it
inserts it, by the fastest path at free-flow speeds. The abstraction needs
every route beforehand, so :func:`routed` runs SUMO's own router,
``duarouter``, on the file once (same network, same default fastest-path
routing) and keeps its output in the cache, keyed by the content of the route
file, the network and the SUMO version: a second run, or another ego of the
same demand, reads the routed copy. The routed file is what the run loads, so
SUMO drives exactly the routes the shield knows.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from sumoshield.errors import ConfigError, SimulationError

_UNROUTED = ("trip", "flow")


def needs_routing(path: Path) -> bool:
    """Whether a route file has a ``<trip>`` or ``<flow>`` given only by its ends."""
    try:
        for _, el in ET.iterparse(path, events=("end",)):
            ends = el.get("from") or el.get("to")
            unrouted = el.get("route") is None and el.find("route") is None
            if el.tag in _UNROUTED and ends and unrouted:
                return True
    except (ET.ParseError, OSError):
        return False  # the demand reader says what is wrong with it
    return False


def routed(path: Path, network: Path) -> Path:
    """``path`` itself, or its routed copy in the cache if it has unrouted trips.

    Raises:
        ConfigError: duarouter cannot route it (its first error, one line).
        SimulationError: There is no duarouter (the ``sumo`` extra).
    """
    if not needs_routing(path):
        return path
    from sumoshield.shield.artifact import cache_dir
    from sumoshield.sim.backend import sumo_binary

    digest = hashlib.sha256()
    for part in (path, network):
        digest.update(Path(part).read_bytes())
    binary = sumo_binary("duarouter")
    digest.update(str(binary.resolve()).encode())
    folder = cache_dir() / "routes"
    out = folder / f"{path.name.split('.')[0]}-{digest.hexdigest()[:16]}.rou.xml"
    if out.is_file():
        return out
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        part = Path(tmp) / "routed.rou.xml"
        cmd = [
            str(binary), "-n", str(network), "-r", str(path), "-o", str(part),
            "--alternatives-output", str(Path(tmp) / "routed.alt.xml"),
            "--no-step-log", "true", "--no-warnings", "true",
        ]  # fmt: skip
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        except OSError as exc:
            raise SimulationError(f"duarouter could not start ({exc}).") from None
        if proc.returncode != 0 or not part.is_file():
            lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
            first = next((ln for ln in lines if "Error" in ln), lines[0] if lines else "")
            raise ConfigError(
                f"Demand file {path.name} has trips without routes, and SUMO's router "
                f"cannot route them on network {Path(network).name}: {first.strip()[:200]}"
            )
        os.replace(part, out)
    return out
