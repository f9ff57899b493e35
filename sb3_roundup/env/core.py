"""The batched roundup world: B arenas stepped at once with numpy, arrays shaped ``(B, N, ...)``.

Both views (the PettingZoo ``ParallelEnv`` with B = 1 and the native SB3 ``VecEnv``) sit on this
class, so they agree by construction. Each arena owns a ``numpy.random.Generator``: placement
at reset and the whole episode's wander noise are drawn from it when the arena resets, so an
arena's episode depends only on its own seed and actions, never on B or on other arenas.

One step (Eq. 12-13 and Section 4):

1. UAV headings change by the clipped heading-rate action, then positions advance at constant
   speed along the new heading (Eq. 13 moves along the old one: docs/environment.md, deviations),
   and are kept inside the arena (a UAV slides along a wall, with the boundary penalty).
2. A UAV that would end inside an obstacle is put back on its surface (the emergency manoeuvre)
   and penalised; UAVs closer than two body radii are penalised (they fly at slightly different
   altitudes, so contact is not resolved physically).
3. Targets wander or escape (``target.py``), never through a UAV's body; caught targets stay put.
4. Detection is shared: once any UAV has been within detection range of a target, all know it.
5. The success test (``encirclement.py``) marks targets rounded up this step; they stay caught.
6. Rewards (``rewards.py``); the episode terminates when every target is caught and is
   truncated at ``max_steps``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_roundup.env.config import RoundupConfig
from sb3_roundup.env.encirclement import is_encircled
from sb3_roundup.env.geometry import norm, push_out_of_discs, reduce_small, wrap_angle
from sb3_roundup.env.observation import ObservationLayout, build_observations
from sb3_roundup.env.rewards import compute_rewards
from sb3_roundup.env.search import SearchRecord
from sb3_roundup.env.target import step_targets


@dataclass
class StepResult:
    """What one batched step returns; all arrays have the arenas as first axis."""

    rewards: np.ndarray  # (B, N)
    terminated: np.ndarray  # (B,)
    truncated: np.ndarray  # (B,)
    newly_caught: np.ndarray  # (B, M)
    reward_terms: dict[str, np.ndarray]  # each (B, N): the unweighted terms of rewards.py


class RoundupCore:
    """State and dynamics of ``n_arenas`` independent roundup arenas.

    :param config: the arena configuration, shared by all arenas.
    :param n_arenas: B, the number of arenas stepped together.
    """

    def __init__(self, config: RoundupConfig, n_arenas: int = 1) -> None:
        if not isinstance(n_arenas, (int, np.integer)) or n_arenas < 1:
            raise ValueError(f"n_arenas={n_arenas!r} is invalid: must be an integer >= 1")
        self.config = cfg = config
        self.n_arenas = B = int(n_arenas)
        N, M, n_obs = cfg.n_uavs, cfg.n_targets, cfg.n_obstacles
        self.layout = ObservationLayout.of(cfg)
        self.uav_pos = np.zeros((B, N, 2))
        self.uav_heading = np.zeros((B, N))
        self.target_pos = np.zeros((B, M, 2))
        self.target_heading = np.zeros((B, M))
        self.obstacle_pos = np.zeros((B, n_obs, 2))
        self.known = np.zeros((B, M), dtype=bool)
        self.caught = np.zeros((B, M), dtype=bool)
        self.escaping = np.zeros((B, M), dtype=bool)
        self.steps = np.zeros(B, dtype=np.int64)
        self.team_return = np.zeros(B)
        self.wander_noise = np.zeros((B, cfg.max_steps, M))
        self.rngs: list[np.random.Generator | None] = [None] * B
        # The searched ground, kept only where it is paid for or observed (it costs a grid test per step).
        self.search = SearchRecord(cfg, B) if cfg.reward_coverage > 0 or cfg.observe_search else None
        # Every possible per-target caught tuple, indexed by its bit code, for the infos to reuse.
        self._flag_tuples = [tuple(bool(code >> j & 1) for j in range(M)) for code in range(2**M)] if M <= 10 else None

    # ------------------------------------------------------------------ reset
    def reset_arenas(
        self,
        arenas: np.ndarray | list[int],
        seeds: list[int | None] | None = None,
        options: list[dict[str, Any] | None] | None = None,
    ) -> None:
        """Start a new episode in each listed arena.

        :param arenas: indices of the arenas to reset.
        :param seeds: per listed arena, a seed that re-creates its generator, or ``None`` to go on
            drawing from the generator it has (a fresh, unseeded one the first time).
        :param options: per listed arena, explicit placements: any of ``uav_positions (N, 2)``,
            ``uav_headings (N,)``, ``target_positions (M, 2)``, ``target_headings (M,)``,
            ``obstacle_positions (O, 2)`` in metres and radians; what is not given is drawn.
        """
        arenas = [int(a) for a in arenas]
        seeds = seeds if seeds is not None else [None] * len(arenas)
        options = options if options is not None else [None] * len(arenas)
        for arena, seed, opts in zip(arenas, seeds, options, strict=True):
            if seed is not None or self.rngs[arena] is None:
                self.rngs[arena] = np.random.default_rng(seed)
            self._reset_one(arena, self.rngs[arena], _check_options(opts or {}, self.config))
        idx = np.asarray(arenas, dtype=np.intp)
        self._update_detection(idx)
        if self.search is not None:  # the ground seen from the start is searched, unpaid
            self.search.clear(idx)
            self.search.update(self.uav_pos[idx], idx)

    def _reset_one(self, k: int, rng: np.random.Generator, opts: dict[str, np.ndarray]) -> None:
        cfg = self.config
        L = cfg.arena_size
        if "obstacle_positions" in opts:
            self.obstacle_pos[k] = opts["obstacle_positions"]
        else:
            lo, hi = 0.2 * L, 0.8 * L
            self.obstacle_pos[k] = _sample_points(rng, cfg.n_obstacles, lo, hi, [], obstacle_spacing(cfg))
        obstacles = [(p, cfg.obstacle_radius) for p in self.obstacle_pos[k]]

        if "target_positions" in opts:
            self.target_pos[k] = opts["target_positions"]
        else:
            margin = cfg.target_radius + cfg.boundary_margin
            keep_out = [(p, r + cfg.target_radius) for p, r in obstacles]
            self.target_pos[k] = _sample_points(rng, cfg.n_targets, margin, L - margin, keep_out, 2 * cfg.target_radius)
        self.target_heading[k] = opts.get("target_headings", rng.uniform(-np.pi, np.pi, cfg.n_targets))

        if "uav_positions" in opts:
            self.uav_pos[k] = opts["uav_positions"]
        else:
            # UAVs start outside every target's detection range, so each episode begins with a search.
            margin = cfg.uav_radius
            keep_out = [(p, r + cfg.uav_radius) for p, r in obstacles]
            keep_out += [(p, cfg.detection_range) for p in self.target_pos[k]]
            self.uav_pos[k] = _sample_points(rng, cfg.n_uavs, margin, L - margin, keep_out, 2 * cfg.uav_radius)
        self.uav_heading[k] = opts.get("uav_headings", rng.uniform(-np.pi, np.pi, cfg.n_uavs))

        self.wander_noise[k] = rng.uniform(-1.0, 1.0, (cfg.max_steps, cfg.n_targets))
        self.known[k] = False
        self.caught[k] = False
        self.escaping[k] = False
        self.steps[k] = 0
        self.team_return[k] = 0.0

    # ------------------------------------------------------------------- step
    def step(self, actions: np.ndarray) -> StepResult:
        """Advance every arena one step with heading-rate actions ``(B, N)`` in [-1, 1] (clipped).

        An action of 1 turns at ``max_turn_rate``; the clip is Eq. 13's bound on a_i.
        """
        cfg = self.config
        actions = np.clip(actions, -1.0, 1.0)
        heading = wrap_angle(self.uav_heading + actions * cfg.max_turn_per_step)
        velocity = cfg.uav_speed * cfg.dt * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
        position = np.clip(self.uav_pos + velocity, cfg.uav_radius, cfg.arena_size - cfg.uav_radius)
        position, hit_obstacle = push_out_of_discs(position, self.obstacle_pos, cfg.obstacle_radius + cfg.uav_radius)
        pair = position[:, :, None, :] - position[:, None, :, :]
        touching = pair[..., 0] ** 2 + pair[..., 1] ** 2 < (2 * cfg.uav_radius) ** 2
        np.einsum("bii->bi", touching)[...] = False
        collided = hit_obstacle | reduce_small(np.logical_or, touching)
        self.uav_pos, self.uav_heading = position, heading

        noise = self.wander_noise[np.arange(self.n_arenas), np.minimum(self.steps, cfg.max_steps - 1)]
        self.target_pos, self.target_heading, self.escaping = step_targets(
            self.target_pos, self.target_heading, position, self.obstacle_pos, self.caught, noise, cfg
        )
        self.steps += 1
        newly_known = self._update_detection()
        newly_searched = None
        if self.search is not None:  # paid while some target is still to be found
            newly_searched = self.search.update(position) * (~self.known).any(axis=1)

        active = ~self.caught
        newly_caught = active & self.success_mask()
        rewards, terms = compute_rewards(
            position, self.target_pos, self.obstacle_pos, active, newly_caught, collided, cfg, newly_known, newly_searched
        )
        self.caught = self.caught | newly_caught
        self.team_return += rewards.sum(axis=1)
        terminated = self.caught.all(axis=1)
        truncated = ~terminated & (self.steps >= cfg.max_steps)
        return StepResult(rewards, terminated, truncated, newly_caught, terms)

    def slot_infos(self, result: StepResult, every_step: bool = True) -> list[dict[str, Any]]:
        """The info dict of every agent after ``step``: ``B * N`` dicts, slot ``k * N + i`` = agent i of arena k.

        ``is_success`` is true once every target of the arena is caught; ``targets_caught`` holds the
        per-target flags (a tuple, shared by the agents of an arena); ``episode_step`` counts steps
        since reset. On an arena's last step, ``TimeLimit.truncated`` tells a time limit (SB3
        bootstraps through it) from a success, and ``team_episode`` carries the paper's team figures:
        ``r``, the episode reward summed over the UAVs, ``l``, the length, ``is_success``, ``n_caught``.

        :param every_step: ``False`` leaves the dicts of arenas that go on empty and fills only those
            of arenas whose episode ends this step, with every key above. SB3's monitors, its
            success buffer and its replay buffers read infos only at an episode's end, so training
            needs no more, and one dict per slot on every step is a sizeable part of a step with
            thousands of arenas.
        """
        n = self.config.n_uavs
        if every_step:
            success = np.repeat(self.caught.all(axis=1), n).tolist()
            steps = np.repeat(self.steps, n).tolist()
            caught = self._caught_tuples(n)
            infos = [
                {"is_success": s, "targets_caught": c, "episode_step": t}
                for s, c, t in zip(success, caught, steps, strict=True)
            ]
        else:
            infos = [{} for _ in range(self.n_arenas * n)]
        for k in np.flatnonzero(result.terminated | result.truncated).tolist():
            team = {
                "r": float(self.team_return[k]),
                "l": int(self.steps[k]),
                "is_success": bool(result.terminated[k]),
                "n_caught": int(self.caught[k].sum()),
            }
            flags = tuple(bool(c) for c in self.caught[k].tolist())
            for info in infos[k * n : (k + 1) * n]:
                if not every_step:
                    info.update(is_success=bool(self.caught[k].all()), targets_caught=flags, episode_step=int(self.steps[k]))
                info["TimeLimit.truncated"] = bool(result.truncated[k])
                info["team_episode"] = dict(team)
        return infos

    def _caught_tuples(self, repeat: int) -> list[tuple[bool, ...]]:
        """Each arena's per-target caught flags as a tuple, repeated for its ``repeat`` agents."""
        if self._flag_tuples is None:
            return [flags for flags in map(tuple, self.caught.tolist()) for _ in range(repeat)]
        codes = np.repeat(self.caught @ (1 << np.arange(self.caught.shape[1])), repeat).tolist()
        return [self._flag_tuples[code] for code in codes]

    def success_mask(self) -> np.ndarray:
        """``(B, M)``: whether each target is encircled right now (ignores whether it was caught before)."""
        cfg = self.config
        return is_encircled(
            self.target_pos,
            self.uav_pos[:, None],
            self.obstacle_pos[:, None],
            arena_size=cfg.arena_size,
            capture_distance=cfg.capture_distance,
            interception_radius=cfg.rho,
            obstacle_radius=cfg.obstacle_radius,
            min_encirclers=cfg.min_encirclers,
        )

    def snapshot(self, arena: int = 0) -> dict[str, np.ndarray]:
        """A copy of one arena's moving state, as the renderer's trail keeps it."""
        return {
            "uav_pos": self.uav_pos[arena].copy(),
            "uav_heading": self.uav_heading[arena].copy(),
            "target_pos": self.target_pos[arena].copy(),
            "caught": self.caught[arena].copy(),
            "known": self.known[arena].copy(),
        }

    def _update_detection(self, arenas: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Mark the targets some UAV is within detection range of as known; return those new to it."""
        dist = norm(self.uav_pos[arenas, :, None, :] - self.target_pos[arenas, None, :, :])
        seen = reduce_small(np.logical_or, dist <= self.config.detection_range, axis=1)
        newly_known = seen & ~self.known[arenas]
        self.known[arenas] |= seen
        return newly_known

    def observations(self, arenas: np.ndarray | slice = slice(None)) -> np.ndarray:
        """``(B, N, obs_size)`` float32 observations of every UAV (of the given arenas only, if listed)."""
        cfg = self.config
        return build_observations(
            self.uav_pos[arenas],
            self.uav_heading[arenas],
            self.target_pos[arenas],
            self.target_heading[arenas],
            self.known[arenas],
            self.caught[arenas],
            self.obstacle_pos[arenas],
            cfg.arena_size,
            cfg.obstacle_radius,
            cfg.uav_radius,
            self.search.features(self.uav_pos[arenas], arenas) if cfg.observe_search else None,
        )


def _sample_points(
    rng: np.random.Generator,
    count: int,
    low: float,
    high: float,
    keep_out: list[tuple[np.ndarray, float]],
    spacing: float,
    max_tries: int = 10_000,
) -> np.ndarray:
    """Draw ``count`` points uniformly in ``[low, high]^2``, outside every ``(centre, radius)`` disc and
    at least ``spacing`` apart, by rejection."""
    points: list[np.ndarray] = []
    for _ in range(max_tries):
        if len(points) == count:
            break
        p = rng.uniform(low, high, 2)
        if all(np.hypot(*(p - c)) >= r for c, r in keep_out) and all(np.hypot(*(p - q)) >= spacing for q in points):
            points.append(p)
    if len(points) < count:
        raise RuntimeError(f"could not place {count} bodies in the arena after {max_tries} tries; the arena is too crowded")
    return np.array(points).reshape(count, 2)


def obstacle_spacing(cfg: RoundupConfig) -> float:
    """Least distance between obstacle centres: a body pushed off one obstacle never lands in another."""
    return 2 * cfg.obstacle_radius + 4 * max(cfg.uav_radius, cfg.target_radius)


def _check_options(options: dict[str, Any], cfg: RoundupConfig) -> dict[str, np.ndarray]:
    """Validate explicit placements. Unknown keys only warn: PettingZoo's API test passes its own."""
    shapes = {
        "uav_positions": (cfg.n_uavs, 2),
        "uav_headings": (cfg.n_uavs,),
        "target_positions": (cfg.n_targets, 2),
        "target_headings": (cfg.n_targets,),
        "obstacle_positions": (cfg.n_obstacles, 2),
    }
    unknown = sorted(set(options) - set(shapes))
    if unknown:
        warnings.warn(f"ignoring unknown reset option(s) {unknown}; known: {sorted(shapes)}", stacklevel=4)
    checked = {}
    for key, shape in shapes.items():
        if key not in options or options[key] is None:
            continue
        value = np.asarray(options[key], dtype=np.float64)
        if value.shape != shape:
            raise ValueError(f"reset option {key!r} has shape {value.shape}; expected {shape}")
        if not np.isfinite(value).all():
            raise ValueError(f"reset option {key!r} contains NaN or inf: {value.tolist()}")
        if key.endswith("positions") and ((value < 0).any() or (value > cfg.arena_size).any()):
            raise ValueError(f"reset option {key!r}={value.tolist()} lies outside the arena [0, {cfg.arena_size}]^2")
        checked[key] = value
    if "obstacle_positions" in checked:
        _check_obstacles(checked["obstacle_positions"], cfg)
    return checked


def _check_obstacles(centres: np.ndarray, cfg: RoundupConfig) -> None:
    wall_gap = cfg.obstacle_radius + 2 * max(cfg.uav_radius, cfg.target_radius)
    if ((centres < wall_gap) | (centres > cfg.arena_size - wall_gap)).any():
        raise ValueError(
            f"reset option 'obstacle_positions'={centres.tolist()}: centres must be >= {wall_gap} m from every wall"
        )
    spacing = obstacle_spacing(cfg)
    for a in range(len(centres)):
        for b in range(a + 1, len(centres)):
            if np.hypot(*(centres[a] - centres[b])) < spacing:
                raise ValueError(f"reset option 'obstacle_positions': obstacles {a} and {b} are closer than {spacing} m")
