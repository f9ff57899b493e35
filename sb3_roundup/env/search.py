"""The ground a team has searched: a grid of cells per arena, marked as the UAVs fly over them.

The arena is cut into ``G x G`` square cells (G = ceil(arena side / ``search_cell``)); a cell is
searched once its centre has been within the detection range of some UAV of the arena. It is what
``RoundupConfig.reward_coverage`` pays for (ground the UAVs choose to cover, which they can learn
to do while a target is still unseen) and what ``RoundupConfig.observe_search`` shows each UAV
(:meth:`SearchRecord.features`): a policy with no memory of its own then knows where the team has
not looked yet.
"""

from __future__ import annotations

import math

import numpy as np

from sb3_roundup.env.config import RoundupConfig


class SearchRecord:
    """Which cells of ``n_arenas`` arenas have been searched.

    :param config: the arenas' configuration (arena side, detection range, ``search_cell``).
    :param n_arenas: B, the arenas recorded.
    """

    def __init__(self, config: RoundupConfig, n_arenas: int) -> None:
        side = math.ceil(config.arena_size / config.search_cell - 1e-9)
        self.centres = (np.arange(side) + 0.5) * (config.arena_size / side)  # (G,), the same on x and y
        self.reach_sq = config.detection_range**2
        self.arena_size = config.arena_size
        self.searched = np.zeros((n_arenas, side, side), dtype=bool)  # (B, G over x, G over y)
        x, y = np.meshgrid(self.centres, self.centres, indexing="ij")
        self.cells = np.stack([x.ravel(), y.ravel()], axis=-1)  # (G * G, 2), in the order of searched's cells

    @property
    def n_cells(self) -> int:
        return self.searched.shape[1] * self.searched.shape[2]

    def clear(self, arenas: np.ndarray) -> None:
        """Forget what the listed arenas had searched (a new episode)."""
        self.searched[arenas] = False

    def update(self, uav_pos: np.ndarray, arenas: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Mark the cells within detection range of the UAVs at ``uav_pos`` ``(b, N, 2)`` of the listed
        arenas; return the share of each arena's cells ``(b,)`` searched for the first time."""
        dx_sq = np.square(self.centres[None, None, :] - uav_pos[..., 0:1])  # (b, N, G)
        dy_sq = np.square(self.centres[None, None, :] - uav_pos[..., 1:2])
        near = (dx_sq[..., :, None] + dy_sq[..., None, :] <= self.reach_sq).any(axis=1)  # (b, G, G)
        new = near & ~self.searched[arenas]
        self.searched[arenas] |= near
        return new.sum(axis=(1, 2)) / self.n_cells

    def features(self, uav_pos: np.ndarray, arenas: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Each UAV's view of the record ``(b, N, 11)``, the fields of ``observation.SEARCH_FIELDS``: the
        unsearched share of the cells whose centres lie in each of 8 sectors of 45 degrees around it (east
        first, counter-clockwise; 0 for a sector with no cell), dx / L and dy / L to the nearest unsearched
        cell's centre (0, 0 once all is searched), and the unsearched share of the arena."""
        open_cells = ~self.searched[arenas].reshape(-1, self.n_cells)  # (b, C)
        n_arenas, n_uavs = uav_pos.shape[:2]
        dx = self.cells[:, 0] - uav_pos[..., 0:1]  # (b, N, C), each axis apart: cheaper than a last axis of 2
        dy = self.cells[:, 1] - uav_pos[..., 1:2]
        sector = np.floor((np.arctan2(dy, dx) + np.pi / 8) / (np.pi / 4)).astype(np.intp) % 8  # 0 = east
        slot = (np.arange(n_arenas * n_uavs).reshape(n_arenas, n_uavs, 1) * 8 + sector).ravel()
        size = n_arenas * n_uavs * 8
        cells = np.bincount(slot, minlength=size).reshape(n_arenas, n_uavs, 8)
        unsearched = np.bincount(slot, weights=np.broadcast_to(open_cells[:, None], sector.shape).ravel(), minlength=size)
        shares = unsearched.reshape(n_arenas, n_uavs, 8) / np.maximum(cells, 1)
        nearest = np.argmin(np.where(open_cells[:, None], dx * dx + dy * dy, np.inf), axis=-1)[..., None]  # (b, N, 1)
        toward = np.concatenate([np.take_along_axis(dx, nearest, -1), np.take_along_axis(dy, nearest, -1)], axis=-1)
        toward = np.where(open_cells.any(axis=-1)[:, None, None], toward / self.arena_size, 0.0)  # (b, N, 2)
        left = np.broadcast_to(open_cells.mean(axis=-1)[:, None, None], (n_arenas, n_uavs, 1))
        return np.concatenate([shares, toward, left], axis=-1)
