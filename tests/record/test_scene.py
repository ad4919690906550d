"""The recording's scene geometry: bodies, forward-set strips, the static map."""

from __future__ import annotations

import numpy as np
import pytest

from sumoshield.record.scene import STRIP_POINTS, camera, oriented_boxes, scene_of, screen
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
    assert gaps[~np.eye(len(points), dtype=bool)].min() > 8.0  # metres: labels never overlap


def test_camera_rests_on_the_zones_and_follows_a_distant_ego() -> None:
    centre = (0.0, 0.0)
    ego = np.array([[0.0, 10.0], [0.0, 250.0], [-100.0, 0.0]])
    look = camera(ego, centre, half_extent_m=45.0, margin_m=12.0)
    np.testing.assert_allclose(look, [[0.0, 0.0], [0.0, 217.0], [-67.0, 0.0]])
    # The ego stays inside the view, ``margin_m`` from its edge at worst.
    assert (np.abs(ego - look) <= 45.0 - 12.0 + 1e-9).all()
