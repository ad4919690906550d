"""The recording's scene geometry: bodies, forward-set strips, the static map."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sumoshield.record.scene import STRIP_POINTS, frame, oriented_boxes, scene_of, screen
from sumoshield.sim.geometry import Interval
from sumoshield.sim.scenario import load_scenario


def test_vehicle_box_extends_back_from_its_front() -> None:
    # Heading east (90 degrees), front at (10, 0), 4 m long, 2 m wide.
    box = oriented_boxes(
        np.array([10.0]),
        np.array([0.0]),
        np.array([90.0]),
        np.array([4.0]),
        np.array([2.0]),
        np.array([1.0]),
    )[0]
    assert box.shape == (5, 2)
    np.testing.assert_allclose(box[0], box[-1])  # closed
    np.testing.assert_allclose(sorted(set(np.round(box[:, 0], 9))), [6.0, 10.0])
    np.testing.assert_allclose(sorted(set(np.round(box[:, 1], 9))), [-1.0, 1.0])


def test_pedestrian_box_is_centred() -> None:
    box = oriented_boxes(
        np.array([0.0]),
        np.array([5.0]),
        np.array([0.0]),
        np.array([0.5]),
        np.array([0.5]),
        np.array([0.0]),
    )[0]
    np.testing.assert_allclose(box[:4].mean(axis=0), screen(np.array([0.0, 5.0])))


def test_forward_set_strip_runs_along_the_stream_path() -> None:
    scene = scene_of(load_scenario("intersection"))
    assert scene.streams
    path = next(iter(scene.streams.values()))
    lo, hi = np.array([10.0, 50.0]), np.array([20.0, 50.0])
    strips = path.strips(lo, hi)
    assert strips.shape == (2, STRIP_POINTS, 2)
    # A 10 m stretch of a straight approach is 10 m long; a point strip has no length.
    lengths = np.linalg.norm(np.diff(strips, axis=1), axis=2).sum(axis=1)
    np.testing.assert_allclose(lengths, [10.0, 0.0], atol=0.05)


def test_static_map_has_the_crossing_and_zones() -> None:
    crosswalk = scene_of(load_scenario("crosswalk")).static_map
    assert crosswalk.crossings and crosswalk.roads
    assert "pedestrian zone" in crosswalk.zone_labels
    intersection = scene_of(load_scenario("intersection")).static_map
    assert intersection.zone_labels[0] == "ego zone"
    assert len(intersection.zones) == 1 + len(scene_of(load_scenario("intersection")).streams)


@pytest.mark.parametrize("name", ["intersection", "crosswalk"])
def test_zone_labels_lie_apart(name: str) -> None:
    m = scene_of(load_scenario(name)).static_map
    points = m.zone_label_points
    assert points.shape == (len(m.zones), 2)
    gaps = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    assert gaps[~np.eye(len(points), dtype=bool)].min() > 7.0  # metres: labels never overlap
    # ... and each lies next to its own zone (at most 3 m past its exit).
    ends = np.array([z[-1] for z in m.zones])
    assert (np.linalg.norm(points - ends, axis=1) <= 3.0 + 1e-9).all()


def test_frame_holds_the_ego_and_the_nearest_junction() -> None:
    junctions = np.array([[0.0, 0.0], [300.0, 0.0]])
    ego = np.array([[0.0, 10.0], [0.0, 250.0], [-100.0, 0.0], [280.0, 5.0], [0.0, 5000.0]])
    look, scale = frame(ego, junctions, half_extent_m=45.0, margin_m=12.0)
    # Near a junction: full size; far out: zoomed out just enough; never below 0.15.
    np.testing.assert_allclose(scale, [1.0, 33.0 / 125.0, 33.0 / 50.0, 1.0, 0.15])
    np.testing.assert_allclose(look[3], [290.0, 2.5])  # the second junction, not the first
    nearest = junctions[[0, 0, 0, 1]]
    for points in (ego[:4], nearest):
        on_screen = scale[:4, None] * (points - look[:4])
        assert (np.abs(on_screen) <= 45.0 - 12.0 + 1e-9).all()


def test_next_zone_is_the_first_not_yet_passed() -> None:
    scene = scene_of(load_scenario("intersection"))
    hull = scene.geometry.ego_zone.entry_m
    two = dataclasses.replace(
        scene, ego_zones=(Interval(hull, hull + 10.0), Interval(hull + 150.0, hull + 160.0))
    )
    # dist_to_zone_m is to the hull's entry: 30 m before it, inside the first
    # zone, between the two (100 m past the hull's entry), past both.
    d = np.array([30.0, -5.0, -100.0, -170.0])
    np.testing.assert_allclose(two.next_zone_m(d), [30.0, 0.0, 50.0, np.nan])
