"""Run whole episodes of a joint policy on many arenas at once and report the paper's figures."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_roundup.env.config import RoundupConfig, make_config
from sb3_roundup.env.core import RoundupCore

#: A joint policy: observations ``(B, N, obs_size)`` -> heading-rate actions ``(B, N)``.
JointPolicy = Callable[[np.ndarray], np.ndarray]


@dataclass
class EpisodeStats:
    """Per-episode results of :func:`run_episodes`, one entry per arena."""

    success: np.ndarray  # (E,) bool: every target caught
    team_reward: np.ndarray  # (E,) episode reward summed over the UAVs
    length: np.ndarray  # (E,) steps
    caught: np.ndarray  # (E,) targets rounded up by the episode's end (partial progress on 2-target presets)

    @property
    def success_rate(self) -> float:
        return float(self.success.mean())

    def summary(self) -> dict[str, Any]:
        """Success rate with a 95% Wilson interval, mean team reward and mean length."""
        n, p = len(self.success), self.success_rate
        z = 1.96
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        return {
            "episodes": n,
            "success_rate": p,
            "success_ci95": (max(0.0, centre - half), min(1.0, centre + half)),
            "mean_team_reward": float(self.team_reward.mean()),
            "std_team_reward": float(self.team_reward.std()),
            "mean_length": float(self.length.mean()),
            "mean_targets_caught": float(self.caught.mean()),
        }


def random_policy(seed: int | None = None) -> JointPolicy:
    """Uniform random heading rates."""
    rng = np.random.default_rng(seed)
    return lambda obs: rng.uniform(-1.0, 1.0, obs.shape[:2])


def run_episodes(
    scenario: str | RoundupConfig,
    policy: JointPolicy,
    n_episodes: int = 100,
    seed: int = 0,
    options: list[dict[str, Any] | None] | None = None,
    **overrides: Any,
) -> EpisodeStats:
    """Play one episode in each of ``n_episodes`` arenas (arena k seeded with ``seed + k``).

    :param options: optional explicit placements per episode (see ``RoundupCore.reset_arenas``).
    """
    cfg = make_config(scenario, **overrides)
    core = RoundupCore(cfg, n_episodes)
    core.reset_arenas(range(n_episodes), seeds=[seed + k for k in range(n_episodes)], options=options)
    running = np.ones(n_episodes, dtype=bool)
    success = np.zeros(n_episodes, dtype=bool)
    team_reward = np.zeros(n_episodes)
    length = np.zeros(n_episodes, dtype=int)
    caught = np.zeros(n_episodes, dtype=int)
    while running.any():
        actions = np.asarray(policy(core.observations()), dtype=np.float64).reshape(n_episodes, cfg.n_uavs)
        result = core.step(actions)
        team_reward += np.where(running, result.rewards.sum(axis=1), 0.0)
        length += running
        ended = running & (result.terminated | result.truncated)
        success |= ended & result.terminated
        caught = np.where(ended, core.caught.sum(axis=1), caught)
        running &= ~ended
    return EpisodeStats(success, team_reward, length, caught)


@dataclass
class RecordedEpisode:
    """One episode with every step's snapshot, for plots and animations."""

    config: RoundupConfig
    obstacle_pos: np.ndarray  # (O, 2)
    trail: list[dict[str, np.ndarray]]
    success: bool
    team_reward: float
    length: int


def record_episode(
    scenario: str | RoundupConfig, policy: JointPolicy, seed: int = 0, options: dict[str, Any] | None = None, **overrides: Any
) -> RecordedEpisode:
    """Play one episode (seeded with ``seed``) and keep every step's snapshot."""
    cfg = make_config(scenario, **overrides)
    core = RoundupCore(cfg, 1)
    core.reset_arenas([0], seeds=[seed], options=[options])
    trail = [core.snapshot()]
    team_reward = 0.0
    while True:
        result = core.step(np.asarray(policy(core.observations()), dtype=np.float64).reshape(1, cfg.n_uavs))
        trail.append(core.snapshot())
        team_reward += float(result.rewards.sum())
        if result.terminated[0] or result.truncated[0]:
            break
    return RecordedEpisode(cfg, core.obstacle_pos[0].copy(), trail, bool(result.terminated[0]), team_reward, len(trail) - 1)


def model_policy(model: Any, deterministic: bool = True) -> JointPolicy:
    """A trained SB3 model as a joint policy: each UAV acts on its own observation (decentralised)."""

    def act(obs: np.ndarray) -> np.ndarray:
        actions, _ = model.predict(obs.reshape(-1, obs.shape[-1]), deterministic=deterministic)
        return np.asarray(actions).reshape(obs.shape[:2])

    return act


def viewed_policy(policy: JointPolicy, view: Callable[[np.ndarray], np.ndarray] | None) -> JointPolicy:
    """``policy`` acting on observations passed through ``view`` (a bound view of
    ``sb3_roundup.env.views``, e.g. ``VIEWS["as-4v1"].bind(config)``); ``None`` leaves it as it is."""
    if view is None:
        return policy
    return lambda obs: policy(view(obs))
