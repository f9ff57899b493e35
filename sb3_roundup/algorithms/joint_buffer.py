"""A replay buffer that samples whole arenas, as a centralised critic needs.

SB3's ``ReplayBuffer`` stores ``(buffer_size // n_envs, n_envs, ...)`` and draws the env slot
independently for every sample, which would pair agent i of one arena and time with agent k of
another. This subclass draws (time, arena) pairs and gathers the arena's N slots together
(``k * N + i``, the order of both VecEnv views), so every sample is one joint transition.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize

#: The arrays of SB3's ReplayBuffer that hold one row per time step.
_STORAGE = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


class JointReplayBufferSamples(NamedTuple):
    """A batch of joint transitions: observations ``(B, N, obs_dim)``, actions ``(B, N, act_dim)``,
    next observations ``(B, N, obs_dim)``, dones ``(B, N, 1)`` (0 where the episode was cut by the
    time limit, so the target bootstraps) and rewards ``(B, N, 1)``."""

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor


class JointReplayBuffer(ReplayBuffer):
    """Replay buffer over ``n_envs = n_arenas * n_agents`` slots that samples whole arenas.

    :param buffer_size: capacity in agent-steps (as SB3 counts), shared by all slots.
    :param observation_space: one agent's observation space.
    :param action_space: one agent's action space.
    :param device: where sampled tensors go.
    :param n_envs: number of VecEnv slots; must be a multiple of ``n_agents``.
    :param n_agents: N, agents per arena.
    :param optimize_memory_usage: not supported (every transition keeps its next observation).
    :param handle_timeout_termination: treat ``TimeLimit.truncated`` ends as not done (bootstrap).
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        n_agents: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
    ) -> None:
        if optimize_memory_usage:
            raise ValueError("JointReplayBuffer does not support optimize_memory_usage=True")
        if n_agents < 1 or n_envs % n_agents:
            raise ValueError(f"n_envs={n_envs} slots cannot be grouped into arenas of n_agents={n_agents}")
        super().__init__(buffer_size, observation_space, action_space, device, n_envs, False, handle_timeout_termination)
        self.n_agents = n_agents
        self.n_arenas = n_envs // n_agents

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> JointReplayBufferSamples:  # type: ignore[override]
        """``batch_size`` joint transitions, (time, arena) drawn uniformly."""
        upper_bound = self.buffer_size if self.full else self.pos
        if upper_bound == 0:
            raise RuntimeError("cannot sample from an empty JointReplayBuffer")
        batch_inds = np.random.randint(0, upper_bound, size=batch_size)
        return self._get_samples(batch_inds, env=env)

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> JointReplayBufferSamples:  # type: ignore[override]
        arenas = np.random.randint(0, self.n_arenas, size=len(batch_inds))
        slots = arenas[:, None] * self.n_agents + np.arange(self.n_agents)  # (B, N)
        times = batch_inds[:, None]
        dones = self.dones[times, slots] * (1 - self.timeouts[times, slots])
        data = (
            self._normalize_obs(self.observations[times, slots], env),
            self.actions[times, slots],
            self._normalize_obs(self.next_observations[times, slots], env),
            dones[..., None],
            self._normalize_reward(self.rewards[times, slots], env)[..., None],
        )
        return JointReplayBufferSamples(*(self.to_torch(x).float() for x in data))

    def __getstate__(self) -> dict:
        """Pickle (``save_replay_buffer``) only the rows written so far while the buffer has not
        wrapped: a checkpoint at 100k agent-steps of a 1M-step buffer then holds a tenth of it,
        not 250 MB of zeros. The rows never written are zeros again when it is loaded."""
        state = self.__dict__.copy()
        if not self.full:
            state |= {name: state[name][: self.pos] for name in _STORAGE} | {"_written_rows": self.pos}
        return state

    def __setstate__(self, state: dict) -> None:
        written = state.pop("_written_rows", None)  # absent: a whole buffer (full, or pickled before trimming)
        if written is not None:
            for name in _STORAGE:
                rows = state[name]
                whole = np.zeros((state["buffer_size"], *rows.shape[1:]), dtype=rows.dtype)
                whole[:written] = rows
                state[name] = whole
        self.__dict__.update(state)
