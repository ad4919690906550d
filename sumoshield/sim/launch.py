"""Starting SUMO for a scenario: its command line, routes, passed-through options and subscriptions.

:func:`start_sumo` is what :class:`~sumoshield.sim.session.SumoSession` does on
entering: write the routes, keep the run's files if asked, make the folders of
SUMO's outputs, add sumo-gui's view settings, open the connection
(:func:`~sumoshield.sim.backend.open_connection`) and subscribe to the
departures and arrivals the session reads every step.
"""

from __future__ import annotations

from pathlib import Path

from sumoshield import inputs
from sumoshield.errors import SimulationError
from sumoshield.sim.backend import Backend, SumoConnection, SumoLaunch, open_connection
from sumoshield.sim.geometry import ConflictGeometry
from sumoshield.sim.overlay import ShieldOverlay, write_view_settings
from sumoshield.sim.replay import keep_sumo_files
from sumoshield.sim.routes import write_routes
from sumoshield.sim.scenario import Scenario
from sumoshield.sim.sumo_args import output_paths


def sumo_options(scenario: Scenario, route_file: Path) -> list[str]:
    """The SUMO command line of a scenario (without the binary)."""
    return [
        "--net-file", str(scenario.network),
        "--route-files", str(route_file),
        "--step-length", repr(scenario.step_length_s),
        "--seed", str(scenario.seed),
        "--begin", repr(scenario.begin_s),
        "--end", repr(scenario.end_s),
        "--collision.check-junctions", "true",
        "--collision.action", "warn",
        "--intermodal-collision.action", "warn",
        "--collision.mingap-factor", "0",
        "--time-to-teleport", "-1",
        "--time-to-teleport.disconnected", "-1",
        "--pedestrian.model", "striping",
        "--no-step-log", "true",
        "--no-warnings", "true",
        "--duration-log.disable", "true",
        "--verbose", "false",
    ]  # fmt: skip


def start_sumo(
    scenario: Scenario, geometry: ConflictGeometry, launch: SumoLaunch, folder: Path
) -> tuple[SumoConnection, ShieldOverlay | None]:
    """Start SUMO on ``scenario`` with its files in ``folder``.

    Returns:
        The open connection, subscribed to the departed and arrived vehicles and
        persons, and in sumo-gui the overlay that draws the shield's view (None
        headless). The caller closes the connection, also when this raises after
        opening it (then it is closed here).
    """
    ego_lane = int(geometry.ego_path.lane_ids[0].rsplit("_", 1)[1])
    # Clear of the crossing its first lane may start at (SUMO's default would
    # insert it with its back in that crossing's zone).
    ego_pos = geometry.clear_departure_m(scenario.ego.length_m)
    routes = write_routes(scenario, folder / "routes.rou.xml", ego_lane, ego_pos)
    options = sumo_options(scenario, routes)
    if launch.keep_files is not None:
        keep_sumo_files(launch.keep_files, options, routes)
    passed = [*scenario.sumo_options, *launch.options]
    for out in output_paths(passed):
        inputs.make_dir(out.parent, "SUMO output", of=out)
    overlay = None
    if launch.backend is Backend.GUI:
        settings = write_view_settings(folder)
        passed = [*passed, "--gui-settings-file", str(settings)]
        overlay = ShieldOverlay(scenario, geometry)
    conn = open_connection(launch.backend, [*options, *passed], launch.gui_delay_ms)
    c = conn.constants
    subscribed = [
        c.VAR_DEPARTED_VEHICLES_IDS,
        c.VAR_ARRIVED_VEHICLES_IDS,
        c.VAR_DEPARTED_PERSONS_IDS,
        c.VAR_ARRIVED_PERSONS_IDS,
    ]
    try:
        conn.api.simulation.subscribe(subscribed)
    except conn.errors as err:  # TraCI: SUMO stopped right after starting
        error = conn.sumo_error() or err
        conn.close()
        raise SimulationError(f"SUMO failed to start: {error}") from None
    except BaseException:
        conn.close()
        raise
    return conn, overlay
