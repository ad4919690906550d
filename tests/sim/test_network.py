"""Reading a network's facts: once per content, again when the file changes."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from sumoshield.errors import ConfigError
from sumoshield.sim import network
from sumoshield.sim.files import network_path


def test_facts_are_read_once_per_content(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "n.net.xml"
    shutil.copy(network_path("intersection"), path)
    reads: list[Path] = []
    read = network._read

    def counting(p: Path) -> object:
        reads.append(p)
        return read(p)

    monkeypatch.setattr(network, "_read", counting)
    first = network.read_network(path)
    assert network.read_network(path) is first and len(reads) == 1  # remembered
    assert network.read_network(path, "Network file (of a scenario)") is first  # by any name
    assert len(reads) == 1
    # The same bytes under another edge length: a changed file is read again.
    text = path.read_text(encoding="utf-8")
    edge = next(e for e, n in first.length_m.items() if n > 10)
    old = f'{first.length_m[edge]:.2f}"'
    assert old in text
    path.write_text(text.replace(old, f'{first.length_m[edge] + 1:.2f}"', 1), encoding="utf-8")
    second = network.read_network(path)
    assert len(reads) == 2 and second is not first


def test_a_bad_network_is_refused_each_time(tmp_path: Path) -> None:
    path = tmp_path / "bad.net.xml"
    path.write_text("<net/>", encoding="utf-8")
    for _ in range(2):  # a failure is not remembered as a result
        with pytest.raises(ConfigError, match=r"must be a SUMO \.net\.xml network"):
            network.read_network(path)
