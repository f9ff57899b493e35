"""The ground a team has searched: a grid of cells per arena, marked as the UAVs fly over them.

The arena is cut into ``G x G`` square cells (G = ceil(arena side / ``search_cell``)); a cell is
searched once its centre has been within the detection range of some UAV of the arena. It is what
``RoundupConfig.reward_coverage`` pays for: ground the UAVs choose to cover, which they can learn
to do while a target is still unseen.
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
        self.searched = np.zeros((n_arenas, side, side), dtype=bool)  # (B, G over x, G over y)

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
