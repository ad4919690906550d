"""Real runs recorded to real ``.rrd`` files, read back with rerun's own reader."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
import textwrap
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from rerun.chunk import RrdReader

from sumoshield.record import RerunSink, recording_path
from sumoshield.record import paths as P
from sumoshield.runtime.loop import RunConfig, RunResult, run
from sumoshield.sim.scenario import Scenario, load_scenario
from tests.conftest import REPO


def short(name: str, seconds: float = 25.0, seed: int | None = None) -> Scenario:
    """A bundled scenario cut to ``seconds`` after the ego departs."""
    sc = load_scenario(name)
    if seed is not None:
        sc = sc.with_overrides(seed=seed)
    return dataclasses.replace(sc, duration_s=sc.ego.depart_s + seconds)


class Recording:
    """The chunks of an ``.rrd`` file, grouped by entity path."""

    def __init__(self, path: Path) -> None:
        reader = RrdReader(path)
        self.blueprints = reader.blueprints()
        # The time panel of each blueprint, in the order they were sent (the
        # reader lists blueprint stores in no particular order).
        self.time_panels: list[dict[str, Any]] = []
        for store in self.blueprints:
            panel: dict[str, Any] = {}
            for chunk in reader.stream(store=store):
                if chunk.entity_path == "/time_panel":
                    for row in chunk.to_record_batch().to_pylist():
                        panel.update({k: v for k, v in row.items() if v is not None})
            self.time_panels.append(panel)
        self.time_panels.sort(key=lambda panel: panel["log_time"])
        self.temporal: dict[str, list[dict[str, Any]]] = defaultdict(list)
        self.static: dict[str, dict[str, Any]] = defaultdict(dict)
        for chunk in reader.stream():
            rows = chunk.to_record_batch().to_pylist()
            if chunk.is_static:
                for row in rows:
                    self.static[chunk.entity_path].update(row)
            else:
                self.temporal[chunk.entity_path].extend(rows)

    def steps(self, entity: str) -> list[int]:
        return sorted(row[P.STEP] for row in self.temporal[f"/{entity}"])

    def texts(self, entity: str) -> list[str]:
        rows = sorted(self.temporal[f"/{entity}"], key=lambda r: r[P.STEP])
        return [t for row in rows for t in row["TextLog:text"]]

    @property
    def entities(self) -> set[str]:
        return {p.lstrip("/") for p in [*self.temporal, *self.static]}


Recorder = Callable[..., tuple[RunResult, Recording]]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Recorder:
    """Record a short run once per module and configuration."""
    done: dict[tuple[str, bool, int | None], tuple[RunResult, Recording]] = {}

    def record(
        name: str, shielded: bool = True, seed: int | None = None
    ) -> tuple[RunResult, Recording]:
        key = (name, shielded, seed)
        if key not in done:
            out = tmp_path_factory.mktemp("rec") / f"{name}-{shielded}-{seed}.rrd"
            sc = short(name, seed=seed)
            result = run(RunConfig(sc, shielded=shielded), RerunSink(out), quiet=True)
            done[key] = (result, Recording(out))
        return done[key]

    return record


MAP_ENTITIES = {P.MAP_ROADS, P.MAP_EGO_PATH, P.MAP_ZONES, P.MAP_EGO, P.MAP_OTHERS, P.MAP_GHOSTS}
PLOT_ENTITIES = {
    P.SPEED_EGO,
    P.ACCEL_EGO,
    P.DIST_EGO_ZONE,
    P.SHIELD_ACTIONS,
    P.SHIELD_VERDICT,
    P.DECIDE_US,
}


@pytest.mark.parametrize("name", ["intersection", "crosswalk"])
def test_entities_steps_and_metadata(recorded: Recorder, name: str) -> None:
    result, rec = recorded(name)
    assert result.steps > 0
    assert MAP_ENTITIES | PLOT_ENTITIES | {P.MAP_ZONE_LABELS, P.DECISION} <= rec.entities
    # One row per decision step on the step timeline, for every per-step entity.
    for entity in (P.MAP_EGO, P.MAP_OTHERS, P.MAP_GHOSTS, P.SPEED_EGO, P.DECISION):
        assert rec.steps(entity) == list(range(result.steps)), entity
    run_meta = rec.static["/__properties/run"]
    assert run_meta["scenario"] == [name]
    assert run_meta["seed"] == [result.seed]
    assert run_meta["delay"] == [result.delay]
    assert run_meta["info_model"] == ["ego-exact"]
    assert len(run_meta["shield_artifact_hash"][0]) == 64
    assert run_meta["sumo_version"][0][0].isdigit()
    assert rec.static["/__properties/result"]["interventions"] == [result.interventions]


def test_blueprint_is_present(recorded: Recorder) -> None:
    result, rec = recorded("intersection")
    # The layout sent at start, and once the first intervention is known, again with it.
    assert len(rec.blueprints) == (2 if result.interventions else 1)
    assert rec.time_panels[0]["TimePanelBlueprint:timeline"] == [P.SIM_TIME]
    assert "TimePanelBlueprint:time_selection" not in rec.time_panels[0]


def test_recording_opens_at_the_first_intervention(recorded: Recorder) -> None:
    from sumoshield.record.sink import FOCUS_LEAD_S, FOCUS_TAIL_S

    result, rec = recorded("intersection", seed=2)
    assert result.interventions > 0
    rows = sorted(rec.temporal[f"/{P.EV_INTERVENTION}"], key=lambda r: r[P.STEP])
    first, end = rows[0][P.SIM_TIME].total_seconds(), rows[1][P.SIM_TIME].total_seconds()
    # The blueprint sent at the end (the active one) selects the first
    # intervention on sim_time and plays it in a loop.
    panel = rec.time_panels[-1]
    assert panel["TimePanelBlueprint:timeline"] == [P.SIM_TIME]
    (selection,) = panel["TimePanelBlueprint:time_selection"]
    assert selection["min"] == round((first - FOCUS_LEAD_S) * 1e9)
    assert selection["max"] == round((end + FOCUS_TAIL_S) * 1e9)
    assert panel["TimePanelBlueprint:loop_mode"] == [2]  # selection
    assert panel["TimePanelBlueprint:play_state"] == [2]  # playing


def test_every_series_has_a_name_and_time_in_seconds(recorded: Recorder) -> None:
    from sumoshield.record.series import MULTI_SERIES, SERIES

    _, rec = recorded("intersection", seed=2)
    for path, (name, _) in SERIES.items():
        assert rec.static[f"/{path}"]["SeriesLines:names"] == [name], path
    names = rec.static[f"/{P.SHIELD_ACTIONS}"]["SeriesLines:names"]
    assert names == ["proposed by the agent", "applied"]
    assert (
        rec.static[f"/{P.SHIELD_VERDICT}"]["SeriesLines:names"] == MULTI_SERIES[P.SHIELD_VERDICT][0]
    )
    # Equal series stay visible: the first (drawn under) is wider than the second.
    for path in (P.SHIELD_ACTIONS, P.SHIELD_VERDICT):
        under, over = rec.static[f"/{path}"]["SeriesLines:widths"]
        assert under > over, path
    # Every row of every time series carries sim_time, in seconds from the start.
    for path in (P.SPEED_EGO, P.DIST_EGO_ZONE, P.SHIELD_ACTIONS, P.SHIELD_VERDICT):
        rows = rec.temporal[f"/{path}"]
        assert rows and all(r[P.SIM_TIME] is not None for r in rows), path
    times = sorted(r[P.SIM_TIME].total_seconds() for r in rec.temporal[f"/{P.SPEED_EGO}"])
    assert times[1] - times[0] == pytest.approx(0.5)  # one decision period


def test_distance_is_to_the_next_zone_and_stops_past_the_last(recorded: Recorder) -> None:
    _, rec = recorded("intersection", seed=2)
    dist = [row["Scalars:scalars"][0] for row in rec.temporal[f"/{P.DIST_EGO_ZONE}"]]
    assert min(dist) >= 0.0  # never negative: no line running off below the plot
    labels = [t for row in rec.temporal[f"/{P.MAP_EGO_LABEL}"] for t in row["Points2D:labels"]]
    assert any("m to next zone" in t for t in labels)
    assert not any(re.search(r"-\d", t) for t in labels)


def test_zone_labels_show_only_near_full_size(recorded: Recorder) -> None:
    _, rec = recorded("intersection", seed=2)
    assert "Points2D:show_labels" not in rec.static[f"/{P.MAP_ZONE_LABELS}"]  # it would win
    rows = sorted(rec.temporal[f"/{P.MAP_ZONE_LABELS}"], key=lambda r: r[P.STEP])
    shown = [r["Points2D:show_labels"] == [True] for r in rows]
    assert not shown[0]  # the ego departs ~240 m out: the map is zoomed out
    assert any(shown)  # near the junction: labelled


def test_ego_label_says_where_the_next_zone_is() -> None:
    from types import SimpleNamespace

    from sumoshield.record.entities import _ego_label

    kept: Any = SimpleNamespace(verdict=None, proposed=2, applied=2)
    assert _ego_label(13.5, 22.9, kept) == "ego 13.5 m/s, 23 m to next zone"
    assert _ego_label(0.0, 0.4, kept) == "ego 0.0 m/s, 0.4 m to next zone"  # not "0 m"
    assert _ego_label(4.0, 0.0, kept) == "ego 4.0 m/s, in a zone"
    assert _ego_label(13.5, float("nan"), kept) == "ego 13.5 m/s"  # past its last zone
    braked: Any = SimpleNamespace(verdict=SimpleNamespace(intervened=True), proposed=1, applied=0)
    assert _ego_label(9.0, 5.0, braked) == "ego 9.0 m/s, 5 m to next zone · S→D"


@pytest.mark.parametrize(("name", "seed"), [("intersection", 2), ("crosswalk", None)])
def test_intervention_events_match_the_summary(
    recorded: Recorder, name: str, seed: int | None
) -> None:
    result, rec = recorded(name, seed=seed)
    texts = rec.texts(P.EV_INTERVENTION)
    starts = [t for t in texts if t.startswith("intervention:")]
    ends = [
        int(m.group(1))
        for t in texts
        if (m := re.match(r"end(?: \(run ended\))?: \d+\.\d s \((\d+) steps?\)", t))
    ]
    assert len(starts) == len(ends)
    assert sum(ends) == result.interventions
    # "1 step", "2 steps": never "1 steps".
    assert not any(re.search(r"\b1 steps\b", t) for t in texts)
    verdict = [row["Scalars:scalars"][1] for row in rec.temporal[f"/{P.SHIELD_VERDICT}"]]
    assert sum(verdict) == result.interventions
    assert len(rec.texts(P.EV_EMPTY)) == result.empty_allowed_steps


def test_forward_sets_by_kind(recorded: Recorder) -> None:
    _, cars = recorded("intersection")
    _, walkers = recorded("crosswalk")
    car_sets = cars.temporal[f"/{P.MAP_FORWARD_VEHICLES}"]
    assert any(row.get("LineStrips2D:strips") for row in car_sets)
    walker_sets = walkers.temporal[f"/{P.MAP_FORWARD_PEDESTRIANS}"]
    assert any(row.get("Points2D:positions") for row in walker_sets)
    # No archetype is styled without its data ever following (the viewer's error
    # badge "Component 'Points2D:positions' does not exist").
    for rec in (cars, walkers):
        for entity, static in rec.static.items():
            for field in static:
                if field.endswith(":colors") and field.startswith("Points2D"):
                    rows = rec.temporal[entity]
                    assert "Points2D:positions" in static or any(
                        r.get("Points2D:positions") for r in rows
                    ), entity
    assert f"/{P.MAP_FORWARD_PEDESTRIANS}" not in cars.static


def test_camera_keeps_the_ego_in_view(recorded: Recorder) -> None:
    result, rec = recorded("intersection")
    rows = sorted(rec.temporal[f"/{P.MAP}"], key=lambda r: r[P.STEP])
    assert [r[P.STEP] for r in rows] == list(range(result.steps))
    assert all(r.get("Transform3D:translation") for r in rows)


def test_streams_to_a_viewer_while_writing_the_file(tmp_path: Path) -> None:
    # rerun's own gRPC server (what a viewer listens with) on a free port; the
    # run streams to it and writes the file; the file is complete.
    import socket
    import time

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen(
        [sys.executable, "-m", "rerun", "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        for _ in range(100):
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        out = tmp_path / "live.rrd"
        sink = RerunSink(out, connect=url)
        result = run(RunConfig(short("crosswalk", 10.0)), sink, quiet=True)
        assert server.poll() is None  # still serving: it took the stream
    finally:
        server.terminate()
        server.wait(timeout=10)
    assert Recording(out).steps(P.MAP_EGO) == list(range(result.steps))


def test_a_sink_needs_somewhere_to_send() -> None:
    from sumoshield.record import RecordingError

    with pytest.raises(RecordingError, match=re.escape("A recording needs a file")):
        RerunSink(None)


def _colliding() -> tuple[str, int]:
    """An unshielded short run that collides (the reckless agent ignores everyone)."""
    for seed in range(12):
        for name in ("intersection", "crosswalk"):
            r = run(RunConfig(short(name, seed=seed), shielded=False), quiet=True)
            if r.collisions:
                return name, seed
    pytest.fail("no unshielded short run collides in seeds 0..11")


def test_collision_appears_as_an_event(recorded: Recorder) -> None:
    name, seed = _colliding()
    result, rec = recorded(name, shielded=False, seed=seed)
    texts = rec.texts(P.EV_COLLISION)
    ego_texts = [t for t in texts if "(the ego)" in t]
    assert len(ego_texts) == result.collisions
    for _, collider, victim, kind in result.collision_records:
        assert any(f"{collider} hit {victim}, SUMO type {kind!r}" in t for t in ego_texts)
    assert rec.temporal[f"/{P.MAP_COLLISIONS}"]
    # Unshielded: no shield rows, but the agent's actions are there.
    assert rec.steps(P.SHIELD_ACTIONS) == list(range(result.steps))
    assert not rec.temporal[f"/{P.SHIELD_VERDICT}"]


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_killed_run_still_opens(tmp_path: Path) -> None:
    out = tmp_path / "killed.rrd"
    script = textwrap.dedent(
        f"""
        import dataclasses, os
        from pathlib import Path
        from sumoshield.record import RerunSink
        from sumoshield.runtime.loop import RunConfig, run
        from sumoshield.sim.scenario import load_scenario

        class Killed(RerunSink):
            def record(self, step):
                super().record(step)
                if step.step == 24:
                    os._exit(0)  # no close(), no atexit: as if killed

        sc = load_scenario("intersection")
        sc = dataclasses.replace(sc, duration_s=sc.ego.depart_s + 40.0)
        run(RunConfig(sc), Killed(Path({str(out)!r}), flush_every=10), quiet=True)
        raise SystemExit("the run was not killed")
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    rec = Recording(out)
    # Steps 0..19 were flushed; 20..24 were still buffered when the process died.
    assert rec.steps(P.MAP_EGO) == list(range(20))
    assert "/__properties/result" not in rec.static


def test_default_recording_path() -> None:
    sc = load_scenario("intersection").with_overrides(delay=3, seed=7)
    assert recording_path("", RunConfig(sc)) == Path("runs/intersection-delay3-seed7.rrd")
    assert recording_path("", RunConfig(sc, shielded=False)) == Path(
        "runs/intersection-delay3-seed7-unshielded.rrd"
    )
    assert recording_path("x/y.rrd", RunConfig(sc)) == Path("x/y.rrd")
    unsound = RunConfig(sc, shield_delay=1, allow_unsound=True)
    assert recording_path("", unsound) == Path("runs/intersection-delay3-seed7-unsound-shield1.rrd")


def test_an_unsound_run_says_so_in_its_name_and_properties(tmp_path: Path) -> None:
    out = tmp_path / "unsound.rrd"
    sc = short("intersection", seconds=15.0).with_overrides(delay=3)
    run(RunConfig(sc, shield_delay=1, allow_unsound=True), RerunSink(out), quiet=True)
    rec = Recording(out)
    name = "intersection · delay 3 · seed 0 · UNSOUND: injected delay 3 > shield bound 1"
    assert rec.static["/__properties"]["RecordingInfo:name"] == [name]
    props = rec.static["/__properties/run"]
    assert (props["delay"], props["shield_delay"], props["unsound"]) == ([3], [1], [True])
