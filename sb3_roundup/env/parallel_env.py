"""UAV swarm roundup as a PettingZoo ``ParallelEnv``: one arena of the batched simulator.

====================  ===============================================================
Import                ``from sb3_roundup.env import parallel_env``
Agents                ``uav_0 ... uav_{N-1}`` (N = 3, 4, 6, 8 for the four presets)
Parallel API          yes
Manual control        no
Action shape          ``(1,)``
Action values         ``[-1, 1]``: heading rate as a fraction of ``max_turn_rate``
Observation shape     ``(4 + 4 + 7 M + 5 (N - 1) + 4 O,)`` (29 for roundup-3v1)
Observation values    ``[-1, 1]``
====================  ===============================================================

N UAVs flying at constant speed must find and encircle M faster, escaping targets in a square
arena with O circular obstacles (Wei & Wei, Drones 2024, Section 4). The task is fully
cooperative: all agents end together, on success or at the time limit, and no agent leaves early.

Observations
    Own position and heading, wall distances, one token per target (zeros until some UAV has
    detected it; detection is shared), one per teammate, one per obstacle. ``env.layout`` (an
    :class:`~sb3_roundup.env.observation.ObservationLayout`) gives every offset.

Actions
    One continuous value per UAV, the heading rate, clipped to ``[-1, 1]`` and scaled by
    ``max_turn_rate`` (Eq. 13). Wrong shapes and NaN raise ``ValueError``.

Rewards
    Eq. 14-19 (see :mod:`sb3_roundup.env.rewards`): distance band, encirclement angle, obstacle and
    boundary penalties, collisions, and ``+reward_success`` to every UAV per target rounded up.

Arguments
    ``parallel_env(scenario="roundup-3v1", render_mode=None, **overrides)``: ``scenario`` is one of
    ``roundup-3v1``, ``roundup-4v1``, ``roundup-6v2``, ``roundup-8v2`` or a ``RoundupConfig``;
    ``render_mode`` is ``None``, ``"rgb_array"`` or ``"human"``; any ``RoundupConfig`` field can be
    overridden by keyword. ``reset(options=...)`` takes explicit ``uav_positions``,
    ``uav_headings``, ``target_positions``, ``target_headings`` and ``obstacle_positions``.

Version History
    * v0: initial release.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle
from pettingzoo import ParallelEnv

from sb3_roundup.env.config import RoundupConfig, make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.spaces import action_space, check_actions, observation_space


class RoundupParallelEnv(ParallelEnv, EzPickle):
    """PettingZoo view of one roundup arena; see the module docstring for agents, spaces and arguments."""

    metadata = {"name": "roundup_v0", "render_modes": ["human", "rgb_array"], "is_parallelizable": True, "render_fps": 10}

    def __init__(
        self, scenario: str | RoundupConfig = "roundup-3v1", render_mode: str | None = None, **overrides: Any
    ) -> None:
        EzPickle.__init__(self, scenario, render_mode, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is invalid; allowed: None, {self.metadata['render_modes']}")
        self.config = make_config(scenario, **overrides)
        self.render_mode = render_mode
        self.core = RoundupCore(self.config, n_arenas=1)
        self.layout = self.core.layout
        self.possible_agents = [f"uav_{i}" for i in range(self.config.n_uavs)]
        self.agents: list[str] = []
        self._observation_space = observation_space(self.layout)
        self._action_space = action_space()
        self._trail: list[dict[str, np.ndarray]] = []
        self._renderer = None

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._action_space

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        self.core.reset_arenas([0], seeds=[seed], options=[options])
        self.agents = self.possible_agents[:]
        self._trail = [self.core.snapshot()] if self.render_mode else []
        obs = self.core.observations()[0]
        return {agent: obs[i] for i, agent in enumerate(self.agents)}, {agent: {} for agent in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        missing, unknown = set(self.agents) - set(actions), set(actions) - set(self.agents)
        if missing or unknown:
            raise ValueError(
                f"actions must name exactly the live agents {self.agents}; "
                f"missing {sorted(missing)}, unknown {sorted(unknown)}"
            )
        joint = check_actions(
            np.stack([np.asarray(actions[a], dtype=np.float64).reshape(-1) for a in self.agents]), self.config.n_uavs
        )
        result = self.core.step(joint.reshape(1, -1))
        if self.render_mode:  # the trail exists for rendering only; stepping without it copies nothing
            self._trail.append(self.core.snapshot())
        obs = self.core.observations()[0]
        slot_infos = self.core.slot_infos(result)
        agents = self.agents
        rewards = {a: float(result.rewards[0, i]) for i, a in enumerate(agents)}
        terminated = {a: bool(result.terminated[0]) for a in agents}
        truncated = {a: bool(result.truncated[0]) for a in agents}
        observations = {a: obs[i] for i, a in enumerate(agents)}
        infos = dict(zip(agents, slot_infos, strict=True))
        if result.terminated[0] or result.truncated[0]:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminated, truncated, infos

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            raise ValueError("render() needs render_mode='rgb_array' or 'human' at construction")
        from sb3_roundup.env.render import frame, show

        image = frame(self.config, self.core.obstacle_pos[0], self._trail)
        if self.render_mode == "human":
            show(image)
            return None
        return image

    def close(self) -> None:
        from sb3_roundup.env.render import close_window

        if self.render_mode == "human":
            close_window()


def parallel_env(
    scenario: str | RoundupConfig = "roundup-3v1", render_mode: str | None = None, **overrides: Any
) -> RoundupParallelEnv:
    """The PettingZoo ``ParallelEnv`` of a scenario; any ``RoundupConfig`` field can be overridden."""
    return RoundupParallelEnv(scenario, render_mode=render_mode, **overrides)
