"""The success test of a roundup (Fig. 3-5 of the paper), as pure batched functions.

A target is rounded up when at least ``min_encirclers`` UAVs are within the capture distance
and no escape direction is left open. Seen from the target, each blocker closes an arc of
directions:

* a UAV at distance d <= capture distance closes the arc of half-width arcsin(min(1, rho / d))
  around its bearing (rho: the interception radius);
* a wall within the capture distance closes the open half-plane of directions pointing into it,
  so moving along the wall stays possible;
* an obstacle whose surface is within the capture distance closes the arc of half-width
  arcsin(min(1, (r_obstacle + rho) / d)) around its bearing, d being the centre distance.

The three cases of Fig. 4 (open area: 360 degrees to cover, edge: 180, corner: 90) and the
obstacle-assisted case of Fig. 5 all follow. Every function takes arrays with any leading
batch shape ``(...)`` and has no state.
"""

from __future__ import annotations

import numpy as np

from sb3_roundup.env.geometry import norm, reduce_small, wall_distances, wrap_angle

#: Bearings, seen from inside the arena, of the west, east, south and north walls.
_WALL_BEARINGS = np.array([np.pi, 0.0, -np.pi / 2, np.pi / 2])
#: The half-plane a wall closes is open: its edge (along the wall) stays free.
_WALL_HALF_WIDTH = np.pi / 2 - 1e-6
#: Step past the end of an arc at which coverage is probed.
_PROBE = 1e-9


def blocked_arcs(
    target_pos: np.ndarray,
    uav_pos: np.ndarray,
    obstacle_pos: np.ndarray,
    *,
    arena_size: float,
    capture_distance: float,
    interception_radius: float,
    obstacle_radius: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The arcs of escape directions that each blocker closes around a target.

    :param target_pos: ``(..., 2)`` target positions.
    :param uav_pos: ``(..., N, 2)`` UAV positions.
    :param obstacle_pos: ``(..., O, 2)`` obstacle centres (O may be 0).
    :return: ``(centres, half_widths, active)``, each ``(..., N + 4 + O)``: UAVs, then the four
        walls (west, east, south, north), then the obstacles.
    """
    to_uav = uav_pos - target_pos[..., None, :]
    uav_dist = norm(to_uav)
    uav_centre = np.arctan2(to_uav[..., 1], to_uav[..., 0])
    uav_half = np.arcsin(np.minimum(1.0, interception_radius / np.maximum(uav_dist, 1e-12)))
    uav_active = uav_dist <= capture_distance

    walls = wall_distances(target_pos, arena_size)
    wall_centre = np.broadcast_to(_WALL_BEARINGS, walls.shape)
    wall_half = np.full(walls.shape, _WALL_HALF_WIDTH)
    wall_active = walls <= capture_distance

    to_obs = obstacle_pos - target_pos[..., None, :]
    obs_dist = norm(to_obs)
    obs_centre = np.arctan2(to_obs[..., 1], to_obs[..., 0])
    obs_half = np.arcsin(np.minimum(1.0, (obstacle_radius + interception_radius) / np.maximum(obs_dist, 1e-12)))
    obs_active = obs_dist - obstacle_radius <= capture_distance

    centres = np.concatenate([uav_centre, wall_centre, obs_centre], axis=-1)
    half_widths = np.concatenate([uav_half, wall_half, obs_half], axis=-1)
    active = np.concatenate([uav_active, wall_active, obs_active], axis=-1)
    return centres, half_widths, active


def circle_covered(centres: np.ndarray, half_widths: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Whether the active closed arcs ``(..., K)`` together cover every direction.

    If some direction is free, the free gap starts right after the end of some arc, so it is
    enough to probe the point just past each active arc's counter-clockwise end.
    """
    probes = centres + half_widths + _PROBE
    offset = np.abs(wrap_angle(probes[..., :, None] - centres[..., None, :]))
    probe_covered = ((offset <= half_widths[..., None, :]) & active[..., None, :]).any(axis=-1)
    return active.any(axis=-1) & (probe_covered | ~active).all(axis=-1)


def is_encircled(
    target_pos: np.ndarray,
    uav_pos: np.ndarray,
    obstacle_pos: np.ndarray,
    *,
    arena_size: float,
    capture_distance: float,
    interception_radius: float,
    obstacle_radius: float,
    min_encirclers: int,
) -> np.ndarray:
    """Whether each target ``(..., 2)`` is rounded up by the UAVs ``(..., N, 2)`` and its surroundings.

    The arc cover is only computed where enough UAVs are within the capture distance, which in
    a running simulation is rarely the case.

    :return: ``(...)`` boolean array.
    """
    batch = target_pos.shape[:-1]
    targets = target_pos.reshape(-1, 2)
    n = targets.shape[0]
    uavs = np.broadcast_to(uav_pos, (*batch, *uav_pos.shape[-2:])).reshape(n, *uav_pos.shape[-2:])
    obstacles = np.broadcast_to(obstacle_pos, (*batch, *obstacle_pos.shape[-2:])).reshape(n, *obstacle_pos.shape[-2:])
    offset = uavs - targets[:, None, :]
    near = reduce_small(np.add, (offset[..., 0] ** 2 + offset[..., 1] ** 2 <= capture_distance**2).astype(np.int64))
    near = near >= min_encirclers
    result = np.zeros(n, dtype=bool)
    candidates = np.flatnonzero(near)
    if candidates.size:
        arcs = blocked_arcs(
            targets[candidates],
            uavs[candidates],
            obstacles[candidates],
            arena_size=arena_size,
            capture_distance=capture_distance,
            interception_radius=interception_radius,
            obstacle_radius=obstacle_radius,
        )
        result[candidates] = circle_covered(*arcs)
    return result.reshape(batch)


def encirclement_context(target_pos: np.ndarray, arena_size: float, capture_distance: float) -> tuple[np.ndarray, np.ndarray]:
    """For targets ``(..., 2)``: how many walls are within the capture distance (0 open, 1 edge, 2 corner)
    and the bearing ``(...)`` that points into them (into the corner when there are two), meaningful
    where there is any."""
    x, y = target_pos[..., 0], target_pos[..., 1]
    west, east = x <= capture_distance, arena_size - x <= capture_distance
    south, north = y <= capture_distance, arena_size - y <= capture_distance
    count = west.astype(np.int64) + east + south + north
    bearing = np.arctan2(north.astype(np.float64) - south, east.astype(np.float64) - west)
    return count, bearing
