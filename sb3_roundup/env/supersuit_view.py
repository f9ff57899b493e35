"""The SuperSuit path to an SB3 VecEnv, with seeding that reaches the PettingZoo environments.

With SuperSuit 3.11 and SB3 2.9, ``concat_vec_envs_v1(..., base_class="stable_baselines3")``
returns an ``SB3VecEnvWrapper`` whose ``seed()`` forwards to a ``ConcatVecEnv`` that has none,
so ``TD3("MlpPolicy", env, seed=0)`` raises ``AttributeError``. :class:`SeededSB3VecEnvWrapper`
keeps the seed and passes it to ``ConcatVecEnv.reset(seed=...)``, which seeds copy k with
``seed + k``: the same seeding the native view uses.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import supersuit as ss
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs
from supersuit.vector.sb3_vector_wrapper import SB3VecEnvWrapper

from sb3_roundup.env.config import RoundupConfig
from sb3_roundup.env.parallel_env import RoundupParallelEnv


class SeededSB3VecEnvWrapper(SB3VecEnvWrapper):
    """SuperSuit's SB3 wrapper around a ``ConcatVecEnv`` of PettingZoo copies, with a working ``seed()``."""

    def __init__(self, venv: Any, n_agents: int) -> None:
        super().__init__(venv)
        self.n_agents = n_agents
        self._pending_seed: int | None = None

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed copy k with ``seed + k`` at the next ``reset()``; returns each slot's arena seed."""
        self._pending_seed = seed
        n_arenas = self.num_envs // self.n_agents
        return [None if seed is None else seed + k for k in range(n_arenas) for _ in range(self.n_agents)]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """This wrapper's own attributes (``render_mode``, ``n_agents``, ``layout``, ``config``) per slot;
        SuperSuit's version asks a ``ConcatVecEnv`` that has no ``get_attr``."""
        if attr_name not in vars(self):
            raise AttributeError(f"{type(self).__name__} has no attribute {attr_name!r}")
        return [vars(self)[attr_name]] * len(list(self._get_indices(indices)))

    def reset(self) -> VecEnvObs:
        observations, self.reset_infos = self.venv.reset(seed=self._pending_seed)
        self._pending_seed = None
        return observations


def supersuit_vec_env(
    scenario: str | RoundupConfig, n_envs: int, render_mode: str | None = None, **overrides: Any
) -> SeededSB3VecEnvWrapper:
    """``n_envs`` copies of the PettingZoo env, through ``pettingzoo_env_to_vec_env_v1`` and ``concat_vec_envs_v1``."""
    par_env = RoundupParallelEnv(scenario, render_mode=render_mode, **overrides)
    markov = ss.pettingzoo_env_to_vec_env_v1(par_env)
    concat = ss.concat_vec_envs_v1(markov, n_envs, num_cpus=0, base_class="gymnasium")
    env = SeededSB3VecEnvWrapper(concat, n_agents=par_env.config.n_uavs)
    env.config = par_env.config
    env.layout = par_env.layout
    return env
