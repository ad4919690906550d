"""What a scenario needs to know of its network: edges, lengths, connections.

Read with sumolib (a plain XML reader, no SUMO session) when a scenario is
loaded, so that a route through an unknown edge, a route whose edges do not
connect, or a departure position beyond its edge is refused before a run starts,
and a file that is not a SUMO network (``network = "pyproject.toml"``) is one
line, not a ``SAXParseException``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sumoshield.errors import ConfigError
from sumoshield.inputs import check_input_file, parse_file


@dataclass(frozen=True, slots=True)
class NetworkFacts:
    """The normal edges of a network and how vehicles can go from one to the next.

    Attributes:
        path: The ``.net.xml`` file.
        length_m: Length of every normal edge, by id.
        successors: Per edge, the edges a vehicle can drive on to.
        pedestrian: Edges with a lane pedestrians may walk on.
    """

    path: Path
    length_m: dict[str, float]
    successors: dict[str, frozenset[str]]
    pedestrian: frozenset[str]


def _read(path: Path) -> Any:
    import sumolib

    net = sumolib.net.readNet(str(path), withInternal=True, withPedestrianConnections=True)
    if not any(_normal(e) for e in net.getEdges()):
        raise ValueError("it has no edges")
    return net


def _normal(edge: Any) -> bool:
    """A normal edge (not a junction's internal lane, crossing or walking area)."""
    return bool(edge.getFunction() == "")


@dataclass(frozen=True, slots=True)
class _Read:
    facts: NetworkFacts
    net: Any


def read_network(path: Path, what: str = "Network file") -> NetworkFacts:
    """Read the facts of a network file (fails with one line if it is not one).

    Raises:
        ConfigError: If it cannot be read or is not a SUMO network.
    """
    return _read_once(path, what).facts


def read_net(path: Path, what: str = "Network file") -> Any:
    """The sumolib network of a file, with internal edges and pedestrian
    connections: the one parse that the facts, the conflict geometry, the phantoms,
    a demand's routes and the recorder's map all read.

    Raises:
        ConfigError: As :func:`read_network`.
    """
    return _read_once(path, what).net


def _read_once(path: Path, what: str) -> _Read:
    """The network parsed once per content.

    Loading a scenario reads it, and so do a run's world, its geometry and its
    recorder (and a sweep loads its scenarios in the parent and its workers), so
    the parse is remembered by the file's path and the hash of its bytes, whatever
    ``what`` calls it: a file that changed is read again, and hashing is about a
    hundredth of sumolib's parse (ingolstadt21's 1.9 MB: 0.28 s a parse). A
    failure is not remembered (its one line is raised each time).
    """
    check_input_file(path, what)
    try:
        digest = hashlib.blake2b(Path(path).read_bytes(), digest_size=16).hexdigest()
    except OSError as exc:
        raise ConfigError(f"{what} {path} cannot be read ({exc.strerror}).") from None
    key = (Path(path), digest)
    found = _READ.get(key)
    if found is None:
        net = parse_file(Path(path), what, _read, "a SUMO .net.xml network")
        found = _READ[key] = _Read(_facts(Path(path), net), net)
        while len(_READ) > NETWORKS_KEPT:
            del _READ[next(iter(_READ))]
    return found


NETWORKS_KEPT = 8
"""Networks :func:`read_net` remembers."""

_READ: dict[tuple[Path, str], _Read] = {}
"""The networks read, by path and content."""


def _facts(path: Path, net: Any) -> NetworkFacts:
    """The facts of a parsed network: its normal edges only."""
    edges = [e for e in net.getEdges() if _normal(e)]
    ids = {e.getID() for e in edges}
    return NetworkFacts(
        path=Path(path),
        length_m={e.getID(): float(e.getLength()) for e in edges},
        successors={
            e.getID(): frozenset(o.getID() for o in e.getOutgoing() if o.getID() in ids)
            for e in edges
        },
        pedestrian=frozenset(
            e.getID() for e in edges if any(la.allows("pedestrian") for la in e.getLanes())
        ),
    )
