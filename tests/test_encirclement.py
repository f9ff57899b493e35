"""The success test on hand-built geometry: the open, edge, corner and obstacle cases of Fig. 3-5."""

import numpy as np
import pytest

from sb3_roundup.env.config import RoundupConfig
from sb3_roundup.env.encirclement import circle_covered, encirclement_context, is_encircled

CFG = RoundupConfig()  # arena 2500 m, capture distance 250 m, rho = 250 sin 60, obstacle radius 150 m
NO_OBSTACLE = np.zeros((0, 2))
AT_CAPTURE = CFG.capture_distance - 0.01  # "at" the capture distance, clear of rounding


def ring(centre, bearings_deg, distance):
    angles = np.radians(bearings_deg)
    return np.asarray(centre, float) + distance * np.stack([np.cos(angles), np.sin(angles)], axis=-1)


def encircled(target, uavs, obstacles=NO_OBSTACLE, cfg=CFG):
    return bool(
        is_encircled(
            np.asarray(target, float),
            np.asarray(uavs, float),
            np.asarray(obstacles, float),
            arena_size=cfg.arena_size,
            capture_distance=cfg.capture_distance,
            interception_radius=cfg.rho,
            obstacle_radius=cfg.obstacle_radius,
            min_encirclers=cfg.min_encirclers,
        )
    )


OPEN = (1250.0, 1250.0)


def test_three_evenly_spaced_in_the_open_succeed():
    assert encircled(OPEN, ring(OPEN, [90, 210, 330], AT_CAPTURE))
    assert encircled(OPEN, ring(OPEN, [90, 210, 330], 0.6 * CFG.capture_distance))


def test_three_bunched_on_one_side_fail():
    assert not encircled(OPEN, ring(OPEN, [80, 90, 100], 0.9 * CFG.capture_distance))


def test_one_just_outside_the_capture_distance_fails():
    uavs = ring(OPEN, [90, 210, 330], 0.9 * CFG.capture_distance)
    uavs[2] = ring(OPEN, [330], CFG.capture_distance + 1.0)[0]
    assert not encircled(OPEN, uavs)


def test_even_spacing_at_exactly_the_capture_distance_just_closes_the_circle():
    # rho = capture * sin(60 deg): three arcs of half-width 60 deg meet exactly.
    assert encircled(OPEN, ring(OPEN, [0, 120, 240], AT_CAPTURE))
    assert not encircled(OPEN, ring(OPEN, [0, 115, 240], AT_CAPTURE))


def test_edge_wall_blocks_the_half_plane_behind_the_target():
    target = (100.0, 1250.0)  # 100 m from the west wall
    uavs = ring(target, [-60, 0, 60], AT_CAPTURE)  # covers -120..120 degrees
    assert encircled(target, uavs)
    shifted = np.asarray(OPEN)  # the same formation away from every wall leaves 120..240 open
    assert not encircled(shifted, ring(shifted, [-60, 0, 60], AT_CAPTURE))


def test_edge_needs_the_directions_along_the_wall_covered():
    target = (100.0, 1250.0)
    uavs = ring(target, [-20, 0, 20], AT_CAPTURE)  # covers only -80..80: moving along the wall is free
    assert not encircled(target, uavs)


def test_corner_needs_only_a_quarter():
    target = (120.0, 120.0)  # south-west corner: walls close 90..360 degrees
    assert encircled(target, ring(target, [0, 45, 90], AT_CAPTURE))
    assert not encircled(OPEN, ring(OPEN, [0, 45, 90], AT_CAPTURE))
    # Near one wall only, the same quarter formation leaves the south open.
    edge = (120.0, 1250.0)
    assert not encircled(edge, ring(edge, [0, 45, 90], AT_CAPTURE))


def test_obstacle_closes_the_one_gap():
    uavs = ring(OPEN, [0, 90, 180], AT_CAPTURE)  # leaves 240..300 degrees open
    assert not encircled(OPEN, uavs)
    obstacle = ring(OPEN, [270], CFG.obstacle_radius + 100.0)  # surface 100 m away, beneath the target
    assert encircled(OPEN, uavs, obstacle)
    far_obstacle = ring(OPEN, [270], CFG.obstacle_radius + CFG.capture_distance + 50.0)
    assert not encircled(OPEN, uavs, far_obstacle)


def test_fewer_than_min_encirclers_fail_even_if_closed():
    target = (120.0, 120.0)
    uavs = ring(target, [20, 70], 0.5 * CFG.capture_distance)  # two UAVs + two walls close every direction
    assert not encircled(target, uavs)
    relaxed = CFG.replace(min_encirclers=2, n_uavs=3)
    assert encircled(target, uavs, cfg=relaxed)


def test_batched_equals_one_by_one():
    cases = [
        (OPEN, ring(OPEN, [90, 210, 330], 200.0)),
        (OPEN, ring(OPEN, [80, 90, 100], 200.0)),
        ((100.0, 1250.0), ring((100.0, 1250.0), [-60, 0, 60], AT_CAPTURE)),
        ((120.0, 120.0), ring((120.0, 120.0), [0, 45, 90], AT_CAPTURE)),
    ]
    targets = np.array([c[0] for c in cases])
    uavs = np.array([c[1] for c in cases])
    batched = is_encircled(
        targets,
        uavs,
        np.zeros((len(cases), 0, 2)),
        arena_size=CFG.arena_size,
        capture_distance=CFG.capture_distance,
        interception_radius=CFG.rho,
        obstacle_radius=CFG.obstacle_radius,
        min_encirclers=3,
    )
    assert batched.tolist() == [encircled(t, u) for t, u in cases] == [True, False, True, True]


def test_circle_covered_basics():
    assert not circle_covered(np.zeros(1), np.full(1, np.pi / 2), np.zeros(1, bool))
    assert not circle_covered(np.array([0.0]), np.array([np.pi / 2]), np.array([True]))
    assert circle_covered(np.array([0.0, np.pi]), np.array([np.pi / 2, np.pi / 2]), np.array([True, True]))
    # Inactive arcs do not count.
    assert not circle_covered(np.array([0.0, np.pi]), np.array([np.pi / 2, np.pi / 2]), np.array([True, False]))


@pytest.mark.parametrize(
    "target, walls, into", [(OPEN, 0, None), ((100.0, 1250.0), 1, np.pi), ((100.0, 2400.0), 2, 3 * np.pi / 4)]
)
def test_context_counts_walls_and_points_into_them(target, walls, into):
    count, bearing = encirclement_context(np.asarray(target), CFG.arena_size, AT_CAPTURE)
    assert count == walls
    if into is not None:  # west wall: pi; north-west corner: 3 pi / 4
        assert bearing == pytest.approx(into)
