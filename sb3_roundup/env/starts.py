"""Starting placements for the paper's three cases (Fig. 4): a target anywhere, at an edge, in a corner.

The env's own draw puts the targets anywhere in the arena, where edges and corners are rare at
the start (they come later, when a target flees into them). To check a policy on the cases the
paper singles out (Figs. 9-10), :func:`start_options` gives per-episode reset options that place
every target near one wall (``edge``) or near two (``corner``): at a distance from the wall in
``[margin, margin + capture_distance]``, where ``margin`` is the env's own least distance of a
target from a wall, so that the capture ring around the target crosses the wall(s) and the UAVs
need only cover 180 (edge) or 90 (corner) degrees. The band stops short of the obstacles' zone,
so a placed target never overlaps an obstacle; UAVs, obstacles and headings are drawn by the env.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_roundup.env.config import RoundupConfig

#: ``anywhere`` is the env's own draw; ``edge`` and ``corner`` place the targets.
START_CASES = ("anywhere", "edge", "corner")

#: Obstacle centres are drawn in [OBSTACLE_ZONE * L, (1 - OBSTACLE_ZONE) * L] (``RoundupCore``).
OBSTACLE_ZONE = 0.2


def wall_band(config: RoundupConfig) -> tuple[float, float]:
    """The distances from a wall at which ``edge`` and ``corner`` place a target, in metres.

    :raises ValueError: if the arena leaves no room between the wall margin and the obstacles.
    """
    low = config.boundary_margin + config.target_radius
    clear_of_obstacles = OBSTACLE_ZONE * config.arena_size - config.obstacle_radius - config.target_radius
    high = min(low + config.capture_distance, clear_of_obstacles)
    if high <= low:
        raise ValueError(
            f"arena_size={config.arena_size} leaves no band between the wall margin ({low:.0f} m) and the "
            f"obstacles ({clear_of_obstacles:.0f} m) to place targets at an edge or in a corner"
        )
    return low, high


def start_options(config: RoundupConfig, case: str, n_episodes: int, seed: int = 0) -> list[dict[str, Any] | None]:
    """Reset options, one per episode, for the starting ``case`` (``anywhere``: ``None`` each).

    ``edge``: each target at a distance in :func:`wall_band` from one wall drawn at random, and in
    the middle three fifths along it (far from the corners). ``corner``: each target within the band
    of the two walls of a random corner. Targets keep the env's least spacing from each other.

    :param seed: seeds the placements (the episodes' own seeds are ``run_episodes``'s).
    :raises ValueError: for an unknown case, naming the allowed ones.
    """
    if case not in START_CASES:
        raise ValueError(f"starting case {case!r} is unknown; allowed: {list(START_CASES)}")
    if case == "anywhere":
        return [None] * n_episodes
    rng = np.random.default_rng(seed)
    return [{"target_positions": _placed_targets(config, case, rng)} for _ in range(n_episodes)]


def _placed_targets(config: RoundupConfig, case: str, rng: np.random.Generator) -> np.ndarray:
    size, (low, high) = config.arena_size, wall_band(config)
    placed: list[np.ndarray] = []
    while len(placed) < config.n_targets:
        inward = rng.uniform(low, high, 2)  # distance from the wall on each axis
        if case == "edge":
            inward[1] = rng.uniform(OBSTACLE_ZONE * size, (1 - OBSTACLE_ZONE) * size)
            inward = rng.permutation(inward)  # the wall is on x or on y
        far_side = rng.random(2) < 0.5  # the wall at 0 or at the arena's size, per axis
        point = np.where(far_side, size - inward, inward)
        if all(np.linalg.norm(point - other) >= 2 * config.target_radius for other in placed):
            placed.append(point)
    return np.array(placed)
