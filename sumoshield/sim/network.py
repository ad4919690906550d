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
from functools import lru_cache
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

    net = sumolib.net.readNet(str(path))
    if not net.getEdges():
        raise ValueError("it has no edges")
    return net


def read_network(path: Path, what: str = "Network file") -> NetworkFacts:
    """Read the facts of a network file (fails with one line if it is not one).

    A run loads its scenario more than once (the shield's spec and game are bound
    from it), so the facts are remembered by the file's path and the hash of its
    bytes (:func:`_facts`): a file that changed is read again, and hashing is
    about a hundredth of sumolib's parse (ingolstadt21's 1.9 MB: 0.28 s a parse).
    """
    check_input_file(path, what)
    try:
        digest = hashlib.blake2b(Path(path).read_bytes(), digest_size=16).hexdigest()
    except OSError as exc:
        raise ConfigError(f"{what} {path} cannot be read ({exc.strerror}).") from None
    return _facts(Path(path), digest, what)


@lru_cache(maxsize=8)
def _facts(path: Path, digest: str, what: str) -> NetworkFacts:
    """:func:`read_network`'s work, once per path and content (``digest``); a
    failure is not remembered (its one line is raised each time)."""
    del digest  # the cache key only
    net = parse_file(path, what, _read, "a SUMO .net.xml network")
    edges = net.getEdges()
    return NetworkFacts(
        path=Path(path),
        length_m={e.getID(): float(e.getLength()) for e in edges},
        successors={e.getID(): frozenset(o.getID() for o in e.getOutgoing()) for e in edges},
        pedestrian=frozenset(
            e.getID() for e in edges if any(la.allows("pedestrian") for la in e.getLanes())
        ),
    )
