"""Sharing UAVs out among targets: greedy nearest pair first, at most ceil(N / targets) to each.

Used by the scripted controller, on what the UAVs observe.
"""

from __future__ import annotations

import numpy as np


def assign_targets(uav_pos: np.ndarray, target_pos: np.ndarray, pursued: np.ndarray) -> np.ndarray:
    """Each UAV's assigned target ``(B, N)``, or -1 where no target is pursued.

    The closest (UAV, target) pair is fixed first, then the next closest among the UAVs not yet
    assigned and the targets not yet full, until every UAV has a target; a target is full with
    ``ceil(N / pursued targets)`` UAVs. With one pursued target every UAV gets it.

    :param uav_pos: ``(B, N, 2)`` UAV positions.
    :param target_pos: ``(B, M, 2)`` target positions.
    :param pursued: ``(B, M)`` targets that may be assigned.
    """
    n_arenas, n_uavs = uav_pos.shape[:2]
    n_targets = target_pos.shape[1]
    dist = np.linalg.norm(uav_pos[:, :, None, :] - target_pos[:, None, :, :], axis=-1)
    dist = np.where(pursued[:, None, :], dist, np.inf)
    capacity = np.ceil(n_uavs / np.maximum(pursued.sum(axis=1), 1)).astype(int)  # (B,)
    group = np.full((n_arenas, n_uavs), -1)
    load = np.zeros((n_arenas, n_targets), dtype=int)
    rows = np.arange(n_arenas)
    for _ in range(n_uavs):
        flat = dist.reshape(n_arenas, -1).argmin(axis=1)
        uav, tgt = np.divmod(flat, n_targets)
        valid = np.isfinite(dist[rows, uav, tgt])
        group[rows[valid], uav[valid]] = tgt[valid]
        load[rows[valid], tgt[valid]] += 1
        dist[rows, uav, :] = np.inf
        full = load >= capacity[:, None]
        dist = np.where(full[:, None, :], np.inf, dist)
    return group
