"""The shaped roundup reward of Eq. 14-19, batched over arenas and UAVs.

Every term is normalised to about [-1, 0] so no term dwarfs another, then weighted by the
coefficients of ``RoundupConfig`` (alpha, beta, gamma, delta of Eq. 19):

* r_d (Eq. 14), distance to the UAV's focus target (its nearest target not yet caught): 0 within
  the capture distance c, ``-0.5 (d - c) / (D_a - c)`` out to the detection range D_a, and
  ``-0.5 - 0.5 (d - D_a) / L`` beyond it (L: arena side). The paper's band (-1/d inside the
  target's perception range D_t, 0 up to D_a, -d beyond) penalises the very distance its own
  success test requires (every encircler within D_t), and is unbounded and in raw units; ours
  keeps its outer part and pulls steadily to the capture ring.
* r_ang (Eq. 15), ``-((psi - psi*)^2 + (phi - phi*)^2) / (2 pi)^2``: psi and phi are the angular
  gaps, seen from the focus target, to the nearest UAV on either side among those sharing that
  focus; psi* = 2 pi / n in the open, pi / n at an edge, pi / (2 n) in a corner, with
  n = n_uavs // n_targets UAVs per target.
* r_ob (Eq. 16), ``-clip(1 - s / m_o, 0, 1)`` per obstacle, s the distance from the UAV's body
  to the obstacle's surface and m_o the obstacle margin: the paper's -1/d only near the obstacle.
* r_bou (Eq. 17), exactly the paper's ``-0.5 (d_a - d) / d_a`` inside the boundary margin d_a.
* collisions: ``-reward_collision`` on a step a UAV touches an obstacle or another UAV.
* success (Eq. 18-19): ``+reward_success`` to every UAV for each target rounded up this step.
"""

from __future__ import annotations

import numpy as np

from sb3_roundup.env.config import RoundupConfig
from sb3_roundup.env.encirclement import encirclement_context
from sb3_roundup.env.geometry import TWO_PI, nearest_wall_distance, norm, reduce_small


def focus_targets(uav_pos: np.ndarray, target_pos: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each UAV's nearest active target ``(B, N)`` and the distance to it ``(B, N)``."""
    dist = norm(uav_pos[:, :, None, :] - target_pos[:, None, :, :])  # (B, N, M)
    dist = np.where(active[:, None, :], dist, np.inf)
    focus = np.zeros(dist.shape[:2], dtype=np.intp)
    best = dist[..., 0]
    for j in range(1, dist.shape[-1]):  # argmin over a short axis, as a loop (see reduce_small)
        closer = dist[..., j] < best
        focus = np.where(closer, j, focus)
        best = np.where(closer, dist[..., j], best)
    return focus, best


def angular_gaps(bearing: np.ndarray, group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gaps ``(B, N)`` from each UAV's bearing to the next UAV counter-clockwise and clockwise.

    :param bearing: ``(B, N)`` bearings of the UAVs seen from their focus targets.
    :param group: ``(B, N, N)`` whether UAV k shares UAV i's focus (the diagonal is ignored).
    :return: ``(psi, phi)``; 2 pi when a UAV has no partner.
    """
    n = bearing.shape[1]
    diff = bearing[:, None, :] - bearing[:, :, None]  # (B, i, k), in (-2 pi, 2 pi)
    ccw = np.where(diff < 0, diff + TWO_PI, diff)  # counter-clockwise gap from i to k, in [0, 2 pi)
    cw = np.where(ccw > 0, TWO_PI - ccw, 0.0)
    partner = group & ~np.eye(n, dtype=bool)
    psi = reduce_small(np.minimum, np.where(partner, ccw, TWO_PI))
    phi = reduce_small(np.minimum, np.where(partner, cw, TWO_PI))
    return psi, phi


def compute_rewards(
    uav_pos: np.ndarray,
    target_pos: np.ndarray,
    obstacle_pos: np.ndarray,
    active: np.ndarray,
    newly_caught: np.ndarray,
    collided: np.ndarray,
    cfg: RoundupConfig,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Per-UAV rewards ``(B, N)`` and the unweighted terms that make them up.

    :param active: ``(B, M)`` targets not caught before this step (those the UAVs pursue).
    :param newly_caught: ``(B, M)`` targets rounded up on this step.
    :param collided: ``(B, N)`` UAVs that touched an obstacle or another UAV on this step.
    """
    n_arenas, n_uavs = uav_pos.shape[:2]
    any_active = active.any(axis=1, keepdims=True)
    focus, dist = focus_targets(uav_pos, target_pos, active)
    dist = np.where(any_active, dist, cfg.detection_range)

    band = max(cfg.detection_range - cfg.capture_distance, 1e-9)
    r_d = np.where(
        dist <= cfg.capture_distance,
        0.0,
        np.where(
            dist <= cfg.detection_range,
            -0.5 * (dist - cfg.capture_distance) / band,
            -0.5 - 0.5 * (dist - cfg.detection_range) / cfg.arena_size,
        ),
    )

    focus_pos = target_pos[np.arange(n_arenas)[:, None], focus]  # (B, N, 2)
    to_uav = uav_pos - focus_pos
    bearing = np.arctan2(to_uav[..., 1], to_uav[..., 0])
    psi, phi = angular_gaps(bearing, focus[:, :, None] == focus[:, None, :])
    per_target = max(1, cfg.n_uavs // cfg.n_targets)
    walls_near = encirclement_context(focus_pos, cfg.arena_size, cfg.capture_distance)
    optimum = TWO_PI / per_target / np.where(walls_near >= 2, 4.0, np.where(walls_near == 1, 2.0, 1.0))
    r_ang = -((psi - optimum) ** 2 + (phi - optimum) ** 2) / TWO_PI**2
    r_ang = np.where(any_active, r_ang, 0.0)

    if obstacle_pos.shape[1]:
        surface = norm(uav_pos[:, :, None, :] - obstacle_pos[:, None, :, :])
        surface = surface - cfg.obstacle_radius - cfg.uav_radius
        r_ob = -reduce_small(np.add, np.clip(1.0 - surface / cfg.obstacle_margin, 0.0, 1.0))
    else:
        r_ob = np.zeros((n_arenas, n_uavs))

    wall = nearest_wall_distance(uav_pos, cfg.arena_size)
    r_bou = np.where(wall < cfg.boundary_margin, -0.5 * (cfg.boundary_margin - wall) / cfg.boundary_margin, 0.0)

    r_col = -collided.astype(np.float64)
    r_success = np.broadcast_to(newly_caught.sum(axis=1, keepdims=True).astype(np.float64), (n_arenas, n_uavs))

    reward = (
        cfg.reward_distance * r_d
        + cfg.reward_angle * r_ang
        + cfg.reward_obstacle * r_ob
        + cfg.reward_boundary * r_bou
        + cfg.reward_collision * r_col
        + cfg.reward_success * r_success
    )
    terms = {"distance": r_d, "angle": r_ang, "obstacle": r_ob, "boundary": r_bou, "collision": r_col, "success": r_success}
    return reward, terms
