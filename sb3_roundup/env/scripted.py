"""A hand-written pursuer controller: the baseline to beat, and the proof the task can be solved.

It reads only what the UAVs observe (each UAV's own position and heading, the shared target
tokens, the obstacle tokens), and every UAV of an arena computes the same plan from that shared
picture, so it is decentralised in effect. Per arena:

1. **Search** while no uncaught target is known: UAVs are ranked by x and each sweeps its own
   vertical strip of the arena up and down (the heading is the only memory it needs).
2. **Assign**: UAVs are shared out greedily, nearest pair first, among the known uncaught
   targets, ``ceil(N / targets known)`` at most to each.
3. **Stand off**: each group takes evenly spaced slots on a ring outside the target's perception
   range. Slots are spread over the directions the walls leave open (the whole circle in the open,
   a half-circle at an edge, a quarter in a corner), in the order the UAVs already stand around it.
4. **Close in**: once every UAV of the group is near its slot (or the target has been spooked),
   the ring shrinks inside the capture distance and the group converges together.
"""

from __future__ import annotations

import numpy as np

from sb3_roundup.env.assignment import assign_targets
from sb3_roundup.env.config import RoundupConfig
from sb3_roundup.env.geometry import wrap_angle
from sb3_roundup.env.observation import ObservationLayout

_DIRECTIONS = np.linspace(-np.pi, np.pi, 72, endpoint=False)


class ScriptedController:
    """Heading-rate actions for every UAV of B arenas from their observations.

    :param config: the arenas' configuration (arena size, ranges, speeds).
    :param standoff: stand-off ring radius as a multiple of the target's perception range.
    :param close_in: closing ring radius as a multiple of the capture distance.
    :param ready_tolerance: how near its slot each UAV must be before the group closes in, in
        multiples of one step's travel.
    """

    def __init__(
        self, config: RoundupConfig, standoff: float = 1.5, close_in: float = 0.3, ready_tolerance: float = 3.0
    ) -> None:
        self.config = config
        self.layout = ObservationLayout.of(config)
        self.standoff = standoff * config.perception_range
        self.close_in = close_in * config.capture_distance
        self.ready_tolerance = ready_tolerance * config.uav_speed * config.dt

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        """Actions ``(B, N)`` in [-1, 1] for observations ``(B, N, obs_size)``."""
        cfg, lay = self.config, self.layout
        obs = np.asarray(observations, dtype=np.float64)
        L = cfg.arena_size
        own = lay.own.take(obs)[..., 0, :]
        pos = (own[..., :2] + 1.0) * L / 2.0  # (B, N, 2)
        heading = np.arctan2(own[..., 3], own[..., 2])
        tokens = lay.targets.take(obs)[:, 0]  # every UAV shares the target picture: use UAV 0's
        known = tokens[..., lay.field_index("targets", "known")] > 0.5
        caught = tokens[..., lay.field_index("targets", "caught")] > 0.5
        target_pos = pos[:, 0:1, :] + tokens[..., :2] * L  # (B, M, 2)
        pursue = known & ~caught

        goal = self._search_goal(pos, heading)
        group = assign_targets(pos, target_pos, pursue)  # (B, N) target index or -1
        if (group >= 0).any():
            goal = np.where((group >= 0)[..., None], self._ring_goal(pos, target_pos, group), goal)

        steer = goal - pos + self._obstacle_push(obs)
        desired = np.arctan2(steer[..., 1], steer[..., 0])
        return np.clip(wrap_angle(desired - heading) / cfg.max_turn_per_step, -1.0, 1.0)

    def _search_goal(self, pos: np.ndarray, heading: np.ndarray) -> np.ndarray:
        cfg = self.config
        L, n = cfg.arena_size, cfg.n_uavs
        rank = np.argsort(np.argsort(pos[..., 0], axis=1), axis=1)
        strip_x = (rank + 0.5) * L / n
        margin = 0.5 * cfg.detection_range
        going_up = np.sin(heading) >= 0
        up = np.where(going_up, pos[..., 1] < L - margin, pos[..., 1] < margin)
        goal_y = np.where(up, pos[..., 1] + L / 4, pos[..., 1] - L / 4)
        return np.stack([strip_x, goal_y], axis=-1)

    def _ring_goal(self, pos: np.ndarray, target_pos: np.ndarray, group: np.ndarray) -> np.ndarray:
        cfg = self.config
        B, N = group.shape
        goal = np.zeros_like(pos)
        for j in range(target_pos.shape[1]):
            members = group == j
            if not members.any():
                continue
            centre = target_pos[:, j]  # (B, 2)
            offset = pos - centre[:, None, :]
            bearing = np.arctan2(offset[..., 1], offset[..., 0])
            slots = self._slot_angles(centre, bearing, members)
            standoff = centre[:, None, :] + self.standoff * np.stack([np.cos(slots), np.sin(slots)], axis=-1)
            near = np.linalg.norm(pos - standoff, axis=-1) <= self.ready_tolerance
            spooked = np.linalg.norm(offset, axis=-1) <= cfg.perception_range
            ready = (near | ~members).all(axis=1) | (spooked & members).any(axis=1)
            radius = np.where(ready, self.close_in, self.standoff)[:, None]
            ring = centre[:, None, :] + radius[..., None] * np.stack([np.cos(slots), np.sin(slots)], axis=-1)
            goal = np.where(members[..., None], ring, goal)
        return goal

    def _slot_angles(self, centre: np.ndarray, bearing: np.ndarray, members: np.ndarray) -> np.ndarray:
        """Evenly spaced slot bearings ``(B, N)`` over the directions left open by the walls."""
        cfg = self.config
        reach = centre[:, None, :] + self.standoff * np.stack([np.cos(_DIRECTIONS), np.sin(_DIRECTIONS)], axis=-1)
        free = ((reach > cfg.uav_radius) & (reach < cfg.arena_size - cfg.uav_radius)).all(axis=-1)  # (B, 72)
        # Start of the free arc: a free direction whose predecessor is blocked (or -pi if all free).
        start_idx = np.argmax(free & ~np.roll(free, 1, axis=1), axis=1)
        all_free = free.all(axis=1)
        step = 2 * np.pi / len(_DIRECTIONS)
        arc_start = np.where(all_free, 0.0, _DIRECTIONS[start_idx])
        arc_len = free.sum(axis=1) * step
        n = members.sum(axis=1)
        # Order members by their bearing, measured from the arc start (so nobody crosses the wall side).
        rel = np.where(members, (bearing - arc_start[:, None]) % (2 * np.pi), np.inf)
        order = np.argsort(np.argsort(rel, axis=1), axis=1)  # 0..n-1 for members
        frac = np.where(all_free[:, None], order / np.maximum(n, 1)[:, None], (order + 0.5) / np.maximum(n, 1)[:, None])
        slots = arc_start[:, None] + frac * arc_len[:, None]
        # In the open, rotate the whole ring to where the UAVs already stand (least total travel).
        shift = np.angle(np.sum(np.where(members, np.exp(1j * (bearing - slots)), 0), axis=1))
        slots = slots + np.where(all_free, shift, 0.0)[:, None]
        return slots

    def _obstacle_push(self, obs: np.ndarray) -> np.ndarray:
        """Steer off obstacles closer than two steps of travel."""
        cfg, lay = self.config, self.layout
        if not cfg.n_obstacles:
            return 0.0
        tokens = lay.obstacles.take(obs)
        L = cfg.arena_size
        offset = tokens[..., :2] * L  # UAV -> obstacle centre
        surface = tokens[..., 2] * L * np.sqrt(2.0)
        horizon = 2 * cfg.uav_speed * cfg.dt
        weight = np.clip(1.0 - surface / horizon, 0.0, 1.0) * 4 * horizon
        norm = np.maximum(np.linalg.norm(offset, axis=-1), 1e-9)
        return -((weight / norm)[..., None] * offset).sum(axis=-2)
