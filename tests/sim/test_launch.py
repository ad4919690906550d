"""Starting SUMO for a scenario: routes written, departures and arrivals subscribed."""

from __future__ import annotations

from pathlib import Path

from sumoshield.sim.backend import DEFAULT_LAUNCH
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.launch import start_sumo
from sumoshield.sim.scenario import load_scenario


def test_headless_sumo_starts_subscribed_to_departures(tmp_path: Path) -> None:
    sc = load_scenario("intersection")
    conn, overlay = start_sumo(sc, conflict_geometry(sc), DEFAULT_LAUNCH, tmp_path)
    try:
        assert overlay is None  # nothing to draw without sumo-gui
        assert (tmp_path / "routes.rou.xml").is_file()
        c = conn.constants
        departed: list[str] = []
        while conn.api.simulation.getTime() < sc.ego.depart_s + 1.0:
            conn.api.simulationStep()
            departed += conn.api.simulation.getSubscriptionResults()[c.VAR_DEPARTED_VEHICLES_IDS]
        assert EGO_ID in departed
    finally:
        conn.close()
