"""The per-agent observation: a flat vector of entity tokens, and the layout that splits it.

Layout for N UAVs, M targets and O obstacles (all values in [-1, 1]; L is the arena side and
D = L * sqrt(2) its diagonal; positions are in the arena frame, relative to the observing UAV):

==========  =====  =====================================================================
block       count  fields
==========  =====  =====================================================================
own         1      x, y (scaled to [-1, 1]), cos heading, sin heading
walls       1      distance to the west, east, south, north walls / L
targets     M      dx / L, dy / L, distance / D, cos heading, sin heading, known, caught
teammates   N - 1  dx / L, dy / L, distance / D, cos heading, sin heading (other UAVs in index order)
obstacles   O      dx / L, dy / L, surface distance / D, radius / L
search      0 / 1  the team's searched ground (only with ``RoundupConfig.observe_search``):
                   the unsearched share of the cells in each of 8 sectors around the UAV
                   (east, north-east, ... south-east), dx / L and dy / L to the nearest
                   unsearched cell's centre, the unsearched share of the whole arena
==========  =====  =====================================================================

A target token is all zeros until some UAV has detected that target (shared detection); once
known it stays known until it is caught. A caught target's token is zeros again but for its
caught flag: the policies see the targets still to round up, and an attention masked on
``known`` drops the caught ones (sb3-roundup 0.1 kept a caught target's position in its token).
Policies should use :class:`ObservationLayout` rather than offsets.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from sb3_roundup.env.config import RoundupConfig
from sb3_roundup.env.geometry import norm, wall_distances

OWN_FIELDS = ("x", "y", "cos_heading", "sin_heading")
WALL_FIELDS = ("west", "east", "south", "north")
TARGET_FIELDS = ("dx", "dy", "distance", "cos_heading", "sin_heading", "known", "caught")
TEAMMATE_FIELDS = ("dx", "dy", "distance", "cos_heading", "sin_heading")
OBSTACLE_FIELDS = ("dx", "dy", "surface_distance", "radius")
SECTORS = ("east", "north_east", "north", "north_west", "west", "south_west", "south", "south_east")
SEARCH_FIELDS = (*SECTORS, "dx", "dy", "unsearched")


@dataclass(frozen=True)
class EntityBlock:
    """``count`` tokens of ``len(fields)`` values each, stored from ``start`` in the flat vector."""

    name: str
    start: int
    count: int
    fields: tuple[str, ...]

    @property
    def width(self) -> int:
        return len(self.fields)

    @property
    def stop(self) -> int:
        return self.start + self.count * self.width

    def take(self, obs: np.ndarray) -> np.ndarray:
        """This block's tokens ``(..., count, width)`` from flat observations ``(..., size)`` (numpy or torch)."""
        return obs[..., self.start : self.stop].reshape(*obs.shape[:-1], self.count, self.width)


@dataclass(frozen=True)
class ObservationLayout:
    """Where each entity's tokens sit in the flat observation vector."""

    own: EntityBlock
    walls: EntityBlock
    targets: EntityBlock
    teammates: EntityBlock
    obstacles: EntityBlock
    #: The searched-ground block, last; ``None`` (a class default, so that layouts saved before it read
    #: the same) where the observation has none.
    search: EntityBlock | None = None

    @classmethod
    @functools.lru_cache(maxsize=64)  # immutable, and built on every observation: share one per shape
    def build(cls, n_uavs: int, n_targets: int, n_obstacles: int, search: bool = False) -> ObservationLayout:
        blocks = {}
        start = 0
        for name, count, fields in (
            ("own", 1, OWN_FIELDS),
            ("walls", 1, WALL_FIELDS),
            ("targets", n_targets, TARGET_FIELDS),
            ("teammates", n_uavs - 1, TEAMMATE_FIELDS),
            ("obstacles", n_obstacles, OBSTACLE_FIELDS),
            *((("search", 1, SEARCH_FIELDS),) if search else ()),
        ):
            blocks[name] = EntityBlock(name, start, count, fields)
            start = blocks[name].stop
        return cls(**blocks)

    @classmethod
    def of(cls, config: RoundupConfig) -> ObservationLayout:
        """The layout of a ``RoundupConfig``'s observations."""
        return cls.build(config.n_uavs, config.n_targets, config.n_obstacles, config.observe_search)

    @property
    def blocks(self) -> tuple[EntityBlock, ...]:
        blocks = (self.own, self.walls, self.targets, self.teammates, self.obstacles)
        return blocks if self.search is None else (*blocks, self.search)

    @property
    def size(self) -> int:
        return self.blocks[-1].stop

    def split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """All blocks' tokens, keyed by block name."""
        return {block.name: block.take(obs) for block in self.blocks}

    def field_index(self, block: str, field: str) -> int:
        """Column of ``field`` inside a token of ``block`` (e.g. ``("targets", "known")``)."""
        return getattr(self, block).fields.index(field)

    def describe(self) -> str:
        """The token counts in words, for error messages: ``"2 targets, 5 teammates, 1 obstacle"`` (and
        ``", the searched ground"`` where the layout has it)."""
        counts = ((self.targets.count, "target"), (self.teammates.count, "teammate"), (self.obstacles.count, "obstacle"))
        words = ", ".join(f"{count} {noun}{'' if count == 1 else 's'}" for count, noun in counts)
        return words if self.search is None else words + ", the searched ground"


@functools.lru_cache(maxsize=16)
def teammate_index(n_uavs: int) -> np.ndarray:
    """``(N, N - 1)``: for UAV i, the other UAVs in increasing index order (cached; do not modify)."""
    return np.array([[k for k in range(n_uavs) if k != i] for i in range(n_uavs)], dtype=np.intp).reshape(n_uavs, n_uavs - 1)


def build_observations(
    uav_pos: np.ndarray,
    uav_heading: np.ndarray,
    target_pos: np.ndarray,
    target_heading: np.ndarray,
    known: np.ndarray,
    caught: np.ndarray,
    obstacle_pos: np.ndarray,
    arena_size: float,
    obstacle_radius: float,
    uav_radius: float,
    search: np.ndarray | None = None,
) -> np.ndarray:
    """Observations ``(B, N, size)`` float32 for every UAV of every arena, in the layout above (with the
    search block where ``search``, ``(B, N, len(SEARCH_FIELDS))``, is given)."""
    n_arenas, n_uavs = uav_pos.shape[:2]
    layout = ObservationLayout.build(n_uavs, target_pos.shape[1], obstacle_pos.shape[1], search is not None)
    out = np.empty((n_arenas, n_uavs, layout.size), dtype=np.float32)
    scale, diagonal = 1.0 / arena_size, 1.0 / (arena_size * np.sqrt(2.0))
    cos_h, sin_h = np.cos(uav_heading), np.sin(uav_heading)

    own = layout.own.take(out)[..., 0, :]
    own[..., :2] = uav_pos * (2.0 * scale) - 1.0
    own[..., 2], own[..., 3] = cos_h, sin_h
    layout.walls.take(out)[..., 0, :] = wall_distances(uav_pos, arena_size) * scale

    targets = layout.targets.take(out)  # (B, N, M, 7)
    t_off = target_pos[:, None, :, :] - uav_pos[:, :, None, :]
    visible = (known & ~caught)[:, None, :]
    targets[..., :2] = np.where(visible[..., None], t_off * scale, 0.0)
    targets[..., 2] = np.where(visible, norm(t_off) * diagonal, 0.0)
    targets[..., 3] = np.where(visible, np.cos(target_heading)[:, None, :], 0.0)
    targets[..., 4] = np.where(visible, np.sin(target_heading)[:, None, :], 0.0)
    targets[..., 5] = visible
    targets[..., 6] = (known & caught)[:, None, :]

    others = teammate_index(n_uavs)
    mates = layout.teammates.take(out)  # (B, N, N-1, 5)
    m_off = uav_pos[:, others] - uav_pos[:, :, None, :]
    mates[..., :2] = m_off * scale
    mates[..., 2] = norm(m_off) * diagonal
    mates[..., 3], mates[..., 4] = cos_h[:, others], sin_h[:, others]

    obstacles = layout.obstacles.take(out)  # (B, N, O, 4)
    o_off = obstacle_pos[:, None, :, :] - uav_pos[:, :, None, :]
    obstacles[..., :2] = o_off * scale
    obstacles[..., 2] = np.maximum(norm(o_off) - obstacle_radius - uav_radius, 0.0) * diagonal
    obstacles[..., 3] = obstacle_radius * scale
    if search is not None:
        layout.search.take(out)[..., 0, :] = search
    return out
