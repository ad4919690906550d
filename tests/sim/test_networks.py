"""The committed networks are exactly what their plain-XML sources build."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from sumoshield.sim.files import NETWORK_NAMES, network_path
from tests.conftest import REPO


def _build_module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(
        "build_networks", REPO / "tools" / "build_networks.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", NETWORK_NAMES)
def test_committed_network_is_what_sources_build(name: str, tmp_path: Path) -> None:
    out = tmp_path / f"{name}.net.xml"
    _build_module().build(name, out)
    assert out.read_bytes() == network_path(name).read_bytes()


def test_networks_have_no_timestamp() -> None:
    for name in NETWORK_NAMES:
        assert "generated on" not in network_path(name).read_text(encoding="utf-8")
