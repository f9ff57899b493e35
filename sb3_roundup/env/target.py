"""Target behaviour: wander while no UAV is perceived, escape at full speed when one is.

A wandering target keeps its heading up to a bounded random turn each step (the paper's
"bounded random variable") at ``target_wander_speed``. Once a UAV is within its perception
range it flees at ``target_speed``: away from every UAV it perceives, weighted by closeness,
while steering off walls and obstacles inside their margins. Its heading changes by at most
``target_max_turn`` per step, so an escape is not instantaneous. It cannot pass through a UAV
(its step stops where it would touch a UAV's body), a wall or the obstacle. Caught targets stay put.
"""

from __future__ import annotations

import numpy as np

from sb3_roundup.env.config import RoundupConfig
from sb3_roundup.env.geometry import norm, push_out_of_discs, reduce_small, wall_distances, wrap_angle

#: Inward unit normals of the west, east, south and north walls.
_WALL_NORMALS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


def repulsion(position: np.ndarray, obstacle_pos: np.ndarray, cfg: RoundupConfig, body_radius: float) -> np.ndarray:
    """Steering vectors ``(B, K, 2)`` for points ``(B, K, 2)`` away from walls and obstacles ``(B, O, 2)``.

    Each wall or obstacle contributes its outward normal scaled by how deep the point is
    inside its margin, from 0 at the margin to 1 at contact.
    """
    walls = wall_distances(position, cfg.arena_size) - body_radius
    wall_push = np.clip(1.0 - walls / cfg.boundary_margin, 0.0, 1.0)
    push = wall_push @ _WALL_NORMALS
    if obstacle_pos.shape[-2]:
        away = position[:, :, None, :] - obstacle_pos[:, None, :, :]
        dist = np.maximum(norm(away), 1e-9)
        depth = np.clip(1.0 - (dist - cfg.obstacle_radius - body_radius) / cfg.obstacle_margin, 0.0, 1.0)
        push = push + ((depth / dist)[..., None] * away).sum(axis=-2)
    return push


def blocked_fraction(start: np.ndarray, step: np.ndarray, uav_pos: np.ndarray, contact: float) -> np.ndarray:
    """How much ``(B, M)`` of each target's step ``(B, M, 2)`` it can fly before touching a UAV ``(B, N, 2)``.

    1 where the straight step touches no UAV body (``contact``: the sum of the two radii). A target
    already touching a UAV (one flew into it) is free to move: only entering a body is blocked,
    as UAVs pass each other at slightly different altitudes.
    """
    offset = start[:, :, None, :] - uav_pos[:, None, :, :]  # (B, M, N, 2)
    a = np.maximum(step[..., 0] ** 2 + step[..., 1] ** 2, 1e-12)[..., None]
    b = 2.0 * (offset[..., 0] * step[..., 0, None] + offset[..., 1] * step[..., 1, None])
    c = offset[..., 0] ** 2 + offset[..., 1] ** 2 - contact**2
    disc = b * b - 4.0 * a * c
    entry = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * a)  # first touch along the step, in steps
    outside = c >= -1e-6 * contact**2  # at contact counts as outside: it must not step in
    hits = outside & (disc > 0) & (entry >= -1e-9) & (entry < 1)
    return reduce_small(np.minimum, np.where(hits, np.maximum(entry, 0.0), 1.0))


def step_targets(
    target_pos: np.ndarray,
    target_heading: np.ndarray,
    uav_pos: np.ndarray,
    obstacle_pos: np.ndarray,
    caught: np.ndarray,
    noise: np.ndarray,
    cfg: RoundupConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Advance every target one step.

    :param target_pos: ``(B, M, 2)`` positions.
    :param target_heading: ``(B, M)`` headings.
    :param uav_pos: ``(B, N, 2)`` UAV positions.
    :param obstacle_pos: ``(B, O, 2)`` obstacle centres.
    :param caught: ``(B, M)`` targets already rounded up; they do not move.
    :param noise: ``(B, M)`` wander noise in [-1, 1], drawn per arena at reset.
    :return: ``(positions, headings, escaping)``; ``escaping`` marks targets that perceived a UAV.
    """
    away = target_pos[:, :, None, :] - uav_pos[:, None, :, :]  # (B, M, N, 2)
    dist = np.maximum(norm(away), 1e-9)
    perceived = dist <= cfg.perception_range
    escaping = reduce_small(np.logical_or, perceived) & ~caught
    # Flee along the sum of unit vectors away from perceived UAVs, nearer ones weighing more.
    weight = np.where(perceived, cfg.perception_range / dist**2, 0.0)
    flee = reduce_small(np.add, weight[..., None] * away, axis=-2)
    flee_norm = norm(flee)[..., None]
    flee = np.where(flee_norm > 1e-9, flee / np.maximum(flee_norm, 1e-9), 0.0)

    wander_heading = target_heading + noise * cfg.target_wander_turn
    forward = np.stack([np.cos(wander_heading), np.sin(wander_heading)], axis=-1)
    desired = np.where(escaping[..., None], flee, forward) + 2.0 * repulsion(target_pos, obstacle_pos, cfg, cfg.target_radius)
    desired_heading = np.where(norm(desired) > 1e-9, np.arctan2(desired[..., 1], desired[..., 0]), wander_heading)
    turn = np.clip(wrap_angle(desired_heading - target_heading), -cfg.target_max_turn, cfg.target_max_turn)
    heading = wrap_angle(target_heading + turn)

    speed = np.where(escaping, cfg.target_speed, cfg.target_wander_speed) * cfg.dt
    speed = np.where(caught, 0.0, speed)
    step = speed[..., None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    step = step * blocked_fraction(target_pos, step, uav_pos, cfg.uav_radius + cfg.target_radius)[..., None]
    position = np.clip(target_pos + step, cfg.target_radius, cfg.arena_size - cfg.target_radius)
    position = push_out_of_discs(position, obstacle_pos, cfg.obstacle_radius + cfg.target_radius)[0]
    heading = np.where(caught, target_heading, heading)
    return position, heading, escaping
