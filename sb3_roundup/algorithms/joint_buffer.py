"""A replay buffer that samples whole arenas, as a centralised critic needs.

SB3's ``ReplayBuffer`` stores ``(buffer_size // n_envs, n_envs, ...)`` and draws the env slot
independently for every sample, which would pair agent i of one arena and time with agent k of
another. This subclass draws (time, arena) pairs and gathers the arena's N slots together
(``k * N + i``, the order of both VecEnv views), so every sample is one joint transition.

With ``n_steps > 1`` each sample carries the n-step return, as SB3's ``NStepReplayBuffer`` computes
it: the discounted rewards of up to ``n_steps`` steps of the same slot, cut after the first step
that ends the episode (terminated or truncated) and before the rows not yet overwritten, the
observation and done flag of the last of those steps, and the discount ``gamma ** k`` that the
target's bootstrap takes for ``k`` steps summed.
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
    time limit, so the target bootstraps) and rewards ``(B, N, 1)``; with n-step returns, the
    bootstrap's discount ``(B, N, 1)`` (``None``: one step, the algorithm's gamma), as SB3's
    ``ReplayBufferSamples.discounts``."""

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None = None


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
    :param n_steps: steps summed in each sample's return (1: the one-step transition).
    :param gamma: the discount of those sums (used only with ``n_steps > 1``).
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
        n_steps: int = 1,
        gamma: float = 0.99,
    ) -> None:
        if not isinstance(n_steps, int) or n_steps < 1:
            raise ValueError(f"n_steps={n_steps!r} is invalid: must be an integer >= 1")
        if optimize_memory_usage:
            raise ValueError("JointReplayBuffer does not support optimize_memory_usage=True")
        if n_agents < 1 or n_envs % n_agents:
            raise ValueError(f"n_envs={n_envs} slots cannot be grouped into arenas of n_agents={n_agents}")
        super().__init__(buffer_size, observation_space, action_space, device, n_envs, False, handle_timeout_termination)
        self.n_agents = n_agents
        self.n_arenas = n_envs // n_agents
        self.n_steps, self.gamma = n_steps, gamma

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
        if getattr(self, "n_steps", 1) == 1:  # (buffers pickled before n-step returns have no n_steps)
            last, rewards, discounts = times, self._normalize_reward(self.rewards[times, slots], env), None
        else:
            last, rewards, discounts = self._n_step_returns(times, slots, env)
        dones = self.dones[last, slots] * (1 - self.timeouts[last, slots])
        data = (
            self._normalize_obs(self.observations[times, slots], env),
            self.actions[times, slots],
            self._normalize_obs(self.next_observations[last, slots], env),
            dones[..., None],
            rewards[..., None],
        )
        if discounts is not None:
            data = (*data, discounts[..., None])
        return JointReplayBufferSamples(*(self.to_torch(x).float() for x in data))

    def _n_step_returns(
        self, times: np.ndarray, slots: np.ndarray, env: VecNormalize | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For samples at rows ``times`` ``(B, 1)`` of ``slots`` ``(B, N)``: the row of each one's last
        step ``(B, N)``, its discounted reward sum over up to ``n_steps`` steps ``(B, N)`` and the
        bootstrap's discount ``gamma ** steps summed`` ``(B, N)``."""
        steps = np.arange(self.n_steps)
        rows = (times[..., None] + steps) % self.buffer_size  # (B, 1, n)
        ended = np.logical_or(self.dones[rows, slots[..., None]], self.timeouts[rows, slots[..., None]])  # (B, N, n)
        # The newest row is the last one to sum: the rows after it are older data, or empty.
        ended |= rows == (self.pos - 1) % self.buffer_size
        ended[..., -1] = True
        count = ended.argmax(axis=-1) + 1  # steps summed: up to and including the first end
        summed = steps < count[..., None]
        rewards = self._normalize_reward(self.rewards[rows, slots[..., None]], env)
        returns = (rewards * self.gamma**steps * summed).sum(axis=-1)
        return (times + count - 1) % self.buffer_size, returns, self.gamma**count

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
