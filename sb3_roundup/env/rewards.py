"""The shaped roundup reward of Eq. 14-19, batched over arenas and UAVs.

Every term lies in [-1, 0] (the success and discovery bonuses aside), then is weighted by the coefficients of
``RoundupConfig`` (alpha, beta, gamma, delta of Eq. 19).

**What the distance and angle terms score.** Each UAV works on its *focus*: the nearest target
not yet caught. The two terms are means over the M targets:

* a caught target scores 0 (its job is done: the best value);
* an uncaught target that is not the UAV's focus scores -1 (the worst value);
* the focus scores what the UAV actually achieves on it, in [-1, 0].

So catching a target never lowers a UAV's distance term, nor its catchers' angle terms (the caught
target goes to the best value, and a UAV that moves its focus on to another target moves that
target up from the worst value). The terms use every target's true position, before any UAV has
detected it: a training signal the centralised critics cannot see (their observations hold zeros
for an undetected target); shaping on detected targets only learned worse on the full task
(docs/environment.md).

* r_d (Eq. 14) on the focus at distance d: 0 within the capture distance c,
  ``-0.5 (d - c) / (D_a - c)`` out to the detection range D_a, and
  ``-0.5 - 0.5 (d - D_a) / (L sqrt 2 - D_a)`` beyond (L: arena side), so -1 at the far corner.
  With ``distance_band="detection"`` (not the default) it is 0 out to D_a and
  ``-(d - D_a) / (L sqrt 2 - D_a)`` beyond: no pull inside the detection range.
  The paper's band (-1/d inside the target's perception range D_t, 0 up to D_a, -d beyond)
  penalises the very distance its own success test requires (every encircler within D_t), and is
  unbounded and in raw units; ours keeps its outer part and pulls steadily to the capture ring.
* r_ang (Eq. 15) on the focus: psi and phi are the angular gaps, seen from the target, to the
  nearest UAV on either side among those sharing that focus. Each gap scores
  ``-((gap - psi*) / max(psi*, 2 pi - psi*))^2``, in [-1, 0], and r_ang is the mean over the UAV's
  scored gaps, with psi* = 2 pi / n in the open, pi / n at an edge, pi / (2 n) in a corner
  (n = N // M UAVs per target). Near a wall the *wall gap*, the one gap of the group that
  contains the direction into the wall (or into the corner), is not scored: the wall closes it.
  Then equal spacing is the optimum in the open, the half-plane formation at an edge and the
  quarter-plane formation in a corner, all at 0. (Scoring every gap, as Eq. 15 does, makes equal
  360-degree spacing the team's optimum whatever psi* is, since the gaps always sum to 2 pi.)
  A UAV with no partner on its focus, or whose only gap is the wall gap, scores -1.
* r_ob (Eq. 16), ``-clip(1 - s / m_o, 0, 1)`` per obstacle, s the distance from the UAV's body
  to the obstacle's surface and m_o the obstacle margin: the paper's -1/d only near the obstacle.
* r_bou (Eq. 17), exactly the paper's ``-0.5 (d_a - d) / d_a`` inside the boundary margin d_a.
* collisions: ``-reward_collision`` on a step a UAV touches an obstacle or another UAV.
* success (Eq. 18-19): ``+reward_success`` to every UAV for each target rounded up this step.
* discovery (not in the paper, off by default): ``+reward_discovery`` to every UAV for each target
  first detected this step.
* coverage (not in the paper, off by default): ``+reward_coverage`` times the share of the arena
  first searched this step (``search.py``) to every UAV, while some target is still to be found.
"""

from __future__ import annotations

import numpy as np

from sb3_roundup.env.config import RoundupConfig
from sb3_roundup.env.encirclement import encirclement_context
from sb3_roundup.env.geometry import TWO_PI, nearest_wall_distance, norm, reduce_small


def focus_targets(uav_pos: np.ndarray, target_pos: np.ndarray, pursued: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each UAV's nearest pursued target ``(B, N)`` and the distance to it ``(B, N)`` (inf if none)."""
    dist = norm(uav_pos[:, :, None, :] - target_pos[:, None, :, :])  # (B, N, M)
    dist = np.where(pursued[:, None, :], dist, np.inf)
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


def angle_term(
    bearing: np.ndarray, group: np.ndarray, walls_near: np.ndarray, wall_bearing: np.ndarray, per_target: int
) -> np.ndarray:
    """r_ang ``(B, N)`` in [-1, 0] of UAVs at ``bearing`` from their focus, in groups sharing a focus.

    :param walls_near: ``(B, N)`` walls near each UAV's focus (0 open, 1 edge, 2 corner).
    :param wall_bearing: ``(B, N)`` bearing from the focus into its walls, used where ``walls_near > 0``.
    :param per_target: n, the UAVs meant to encircle one target.
    """
    psi, phi = angular_gaps(bearing, group)
    optimum = TWO_PI / per_target / np.where(walls_near >= 2, 4.0, np.where(walls_near == 1, 2.0, 1.0))
    scale = np.maximum(optimum, TWO_PI - optimum)
    # The wall gap: the counter-clockwise gap from this UAV, or the clockwise one, contains the wall bearing.
    near_wall = walls_near > 0
    score_psi = ~(near_wall & (np.mod(wall_bearing - bearing, TWO_PI) < psi))
    score_phi = ~(near_wall & (np.mod(bearing - wall_bearing, TWO_PI) < phi))
    errors = score_psi * ((psi - optimum) / scale) ** 2 + score_phi * ((phi - optimum) / scale) ** 2
    scored = score_psi.astype(np.int64) + score_phi
    lone = psi >= TWO_PI  # no partner on this focus
    return np.where(lone | (scored == 0), -1.0, -errors / np.maximum(scored, 1))


def distance_term(dist: np.ndarray, cfg: RoundupConfig) -> np.ndarray:
    """r_d ``(...)`` in [-1, 0] of UAVs at distance ``dist`` from their focus."""
    far = max(cfg.arena_size * np.sqrt(2.0) - cfg.detection_range, 1e-9)
    if cfg.distance_band == "detection":
        return np.clip(-(dist - cfg.detection_range) / far, -1.0, 0.0)
    band = max(cfg.detection_range - cfg.capture_distance, 1e-9)
    return np.where(
        dist <= cfg.capture_distance,
        0.0,
        np.where(
            dist <= cfg.detection_range,
            -0.5 * (dist - cfg.capture_distance) / band,
            np.maximum(-0.5 - 0.5 * (dist - cfg.detection_range) / far, -1.0),
        ),
    )


def compute_rewards(
    uav_pos: np.ndarray,
    target_pos: np.ndarray,
    obstacle_pos: np.ndarray,
    active: np.ndarray,
    newly_caught: np.ndarray,
    collided: np.ndarray,
    cfg: RoundupConfig,
    newly_known: np.ndarray | None = None,
    newly_searched: np.ndarray | None = None,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Per-UAV rewards ``(B, N)`` and the unweighted terms that make them up.

    :param active: ``(B, M)`` targets not caught before this step (those the UAVs pursue).
    :param newly_caught: ``(B, M)`` targets rounded up on this step.
    :param collided: ``(B, N)`` UAVs that touched an obstacle or another UAV on this step.
    :param newly_known: ``(B, M)`` targets first detected on this step (none if not given).
    :param newly_searched: ``(B,)`` share of each arena first searched on this step while a target
        was still to be found (none if not given).
    """
    n_arenas, n_uavs = uav_pos.shape[:2]
    n_targets = target_pos.shape[1]
    focus, dist = focus_targets(uav_pos, target_pos, active)
    has_focus = np.isfinite(dist)
    focus_pos = target_pos[np.arange(n_arenas)[:, None], focus]  # (B, N, 2)
    to_uav = uav_pos - focus_pos
    bearing = np.arctan2(to_uav[..., 1], to_uav[..., 0])
    group = (focus[:, :, None] == focus[:, None, :]) & has_focus[:, None, :]
    walls_near, wall_bearing = encirclement_context(focus_pos, cfg.arena_size, cfg.capture_distance)
    per_target = max(1, n_uavs // n_targets)
    focus_d = distance_term(np.where(has_focus, dist, 0.0), cfg)
    focus_ang = angle_term(bearing, group, walls_near, wall_bearing, per_target)
    # Mean over targets: caught 0, uncaught but not the focus -1, the focus what the UAV achieves.
    others = active.sum(axis=1, keepdims=True) - has_focus
    r_d = (np.where(has_focus, focus_d, 0.0) - others) / n_targets
    r_ang = (np.where(has_focus, focus_ang, 0.0) - others) / n_targets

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
    found = np.zeros((n_arenas, 1)) if newly_known is None else newly_known.sum(axis=1, keepdims=True)
    r_discovery = np.broadcast_to(found.astype(np.float64), (n_arenas, n_uavs))
    searched = np.zeros(n_arenas) if newly_searched is None else newly_searched
    r_coverage = np.broadcast_to(searched[:, None], (n_arenas, n_uavs))

    reward = (
        cfg.reward_distance * r_d
        + cfg.reward_angle * r_ang
        + cfg.reward_obstacle * r_ob
        + cfg.reward_boundary * r_bou
        + cfg.reward_collision * r_col
        + cfg.reward_success * r_success
        + cfg.reward_discovery * r_discovery
        + cfg.reward_coverage * r_coverage
    )
    terms = {
        "distance": r_d,
        "angle": r_ang,
        "obstacle": r_ob,
        "boundary": r_bou,
        "collision": r_col,
        "success": r_success,
        "discovery": r_discovery,
        "coverage": r_coverage,
    }
    return reward, terms
