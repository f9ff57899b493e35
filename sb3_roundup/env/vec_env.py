"""The vectorised, parameter-shared view SB3 trains on: B arenas x N agents as B * N VecEnv slots.

Slot ``k * N + i`` is agent i of arena k, the order SuperSuit's ``concat_vec_envs_v1`` uses, so
every algorithm runs unchanged on either backend of :func:`make_vec_env`:

* ``"native"`` (default): :class:`RoundupVecEnv` steps the batched simulator directly, with no
  Python loop over agents in the step.
* ``"supersuit"``: the PettingZoo env through ``pettingzoo_env_to_vec_env_v1`` and
  ``concat_vec_envs_v1``, the ecosystem path, with ``seed()`` mended (SuperSuit 3.11's SB3 wrapper
  forwards it to a ``ConcatVecEnv`` that has no ``seed``).

Both hand SB3 the same truth for the same seed and actions: observations, rewards, dones,
``terminal_observation`` and ``TimeLimit.truncated``. Seeding arena k uses ``seed + k``, as
SuperSuit seeds its copies.

SB3 sees every agent as its own episode: a ``VecMonitor`` on this view logs each arena's episode
N times, so ``rollout/ep_rew_mean`` is the mean *per-UAV* episode reward and
``rollout/success_rate`` the share of arenas that succeeded. The paper's team figures (episode
reward summed over the UAVs, success per arena) are in each final step's ``info["team_episode"]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from sb3_roundup.env.config import RoundupConfig, make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.spaces import action_space, check_actions, observation_space

BACKENDS = ("native", "supersuit")
STEP_INFOS = ("every_step", "episode_end")


class RoundupVecEnv(VecEnv):
    """Native SB3 ``VecEnv`` over ``n_arenas`` roundup arenas, ``n_arenas * n_agents`` slots.

    :param scenario: a preset name or a ``RoundupConfig``.
    :param n_arenas: B, how many arenas to step together.
    :param render_mode: ``None`` or ``"rgb_array"`` (frames of each arena via ``get_images``).
    :param step_infos: ``"every_step"`` (default): every slot's info dict on every step, as
        :meth:`RoundupCore.slot_infos` describes it. ``"episode_end"``: only the slots of arenas whose
        episode ends this step get their dict (every key, ``terminal_observation`` included); the
        others get an empty one. That is all SB3's training reads, so ``sb3-roundup train`` uses it.
    :param overrides: any ``RoundupConfig`` field.
    """

    def __init__(
        self,
        scenario: str | RoundupConfig = "roundup-3v1",
        n_arenas: int = 1,
        render_mode: str | None = None,
        step_infos: str = "every_step",
        **overrides: Any,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r} is invalid; allowed: None, 'rgb_array'")
        if step_infos not in STEP_INFOS:
            raise ValueError(f"step_infos={step_infos!r} is invalid; allowed: {list(STEP_INFOS)}")
        self.step_infos = step_infos
        self.config = make_config(scenario, **overrides)
        self.core = RoundupCore(self.config, n_arenas)
        self.layout = self.core.layout
        self.n_arenas = self.core.n_arenas
        self.n_agents = self.config.n_uavs
        self.render_mode = render_mode
        super().__init__(self.n_arenas * self.n_agents, observation_space(self.layout), action_space())
        self._arena_seeds: list[int | None] = [None] * self.n_arenas
        self._arena_options: list[dict[str, Any] | None] = [None] * self.n_arenas
        self._actions: np.ndarray | None = None

    # -------------------------------------------------------------- SB3 API
    def reset(self) -> VecEnvObs:
        self.core.reset_arenas(range(self.n_arenas), seeds=self._arena_seeds, options=self._arena_options)
        self._arena_seeds = [None] * self.n_arenas
        self._arena_options = [None] * self.n_arenas
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self.core.observations().reshape(self.num_envs, -1)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = check_actions(actions, self.num_envs)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async(actions)")
        B, N = self.n_arenas, self.n_agents
        result = self.core.step(self._actions.reshape(B, N))
        self._actions = None
        obs = self.core.observations()
        infos = self.core.slot_infos(result, every_step=self.step_infos == "every_step")
        done_arenas = np.flatnonzero(result.terminated | result.truncated)
        if done_arenas.size:
            terminal = obs[done_arenas]  # a copy: obs is overwritten with the reset observations below
            for j, k in enumerate(done_arenas.tolist()):
                for i in range(N):
                    infos[k * N + i]["terminal_observation"] = terminal[j, i]
            self.core.reset_arenas(done_arenas)
            obs[done_arenas] = self.core.observations(done_arenas)
        dones = np.repeat(result.terminated | result.truncated, N)
        return obs.reshape(self.num_envs, -1), result.rewards.reshape(-1).astype(np.float32), dones, infos

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed arena k with ``seed + k`` at the next ``reset()`` (as SuperSuit seeds its copies).

        :return: the seed of each slot's arena.
        """
        self._arena_seeds = [None if seed is None else seed + k for k in range(self.n_arenas)]
        return [s for s in self._arena_seeds for _ in range(self.n_agents)]

    def set_options(self, options: list[dict] | dict | None = None) -> None:
        """Reset options for the next ``reset()``: one dict for every arena, or a list with one per arena."""
        if options is None or isinstance(options, dict):
            self._arena_options = [options] * self.n_arenas
        elif len(options) != self.n_arenas:
            raise ValueError(f"set_options got {len(options)} option dicts; expected one per arena ({self.n_arenas})")
        else:
            self._arena_options = list(options)

    def close(self) -> None:
        pass

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One frame per arena (not per slot)."""
        from sb3_roundup.env.render import frame

        return [frame(self.config, self.core.obstacle_pos[k], [self.core.snapshot(k)]) for k in range(self.n_arenas)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(list(self._get_indices(indices)))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        result = getattr(self, method_name)(*method_args, **method_kwargs)
        return [result] * len(list(self._get_indices(indices)))

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(list(self._get_indices(indices)))


def make_vec_env(
    scenario: str | RoundupConfig = "roundup-3v1",
    n_envs: int = 1,
    seed: int | None = None,
    backend: str = "native",
    render_mode: str | None = None,
    step_infos: str = "every_step",
    **overrides: Any,
) -> VecEnv:
    """The parameter-shared SB3 view of ``n_envs`` arenas: ``n_envs * n_agents`` slots.

    :param scenario: a preset name (``sb3-roundup list``) or a ``RoundupConfig``.
    :param n_envs: number of arenas (not slots).
    :param seed: if given, arena k is seeded with ``seed + k`` at the first ``reset()``.
    :param backend: ``"native"`` (fast, default) or ``"supersuit"`` (PettingZoo + SuperSuit).
    :param render_mode: ``None`` or ``"rgb_array"``.
    :param step_infos: ``"every_step"`` or ``"episode_end"`` (:class:`RoundupVecEnv`). SuperSuit's view
        builds its own infos on every step whichever is asked.
    :param overrides: any ``RoundupConfig`` field.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r} is invalid; allowed: {list(BACKENDS)}")
    if not isinstance(n_envs, (int, np.integer)) or isinstance(n_envs, bool) or n_envs < 1:
        raise ValueError(f"n_envs={n_envs!r} is invalid: must be an integer >= 1 (the number of arenas)")
    if step_infos not in STEP_INFOS:
        raise ValueError(f"step_infos={step_infos!r} is invalid; allowed: {list(STEP_INFOS)}")
    if backend == "native":
        env: VecEnv = RoundupVecEnv(scenario, int(n_envs), render_mode, step_infos, **overrides)
    else:
        from sb3_roundup.env.supersuit_view import supersuit_vec_env

        env = supersuit_vec_env(scenario, int(n_envs), render_mode=render_mode, **overrides)
    if seed is not None:
        env.seed(seed)
    return env
