"""MAPPO, multi-agent PPO with parameter sharing and a centralised value, as an SB3 on-policy algorithm."""

from __future__ import annotations

import warnings
from collections import defaultdict
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import explained_variance, obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, is_vecenv_wrapped

from sb3_roundup.algorithms.base import arena_structure
from sb3_roundup.algorithms.rollout_buffer import ArenaRolloutBuffer
from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.policies.attention import SoftAttention, folding
from sb3_roundup.policies.mappo import MAPPOPolicy

SelfMAPPO = TypeVar("SelfMAPPO", bound="MAPPO")


def layout_counts(layout: ObservationLayout) -> tuple[int, ...]:
    """``(uavs, targets, obstacles)`` from which ``ObservationLayout.build`` rebuilds ``layout``, with a
    fourth count, 1, where it has the searched-ground block (a layout without one keeps three, as
    models saved before the block do)."""
    counts = (layout.teammates.count + 1, layout.targets.count, layout.obstacles.count)
    counts += () if layout.search is None else (1,)
    if ObservationLayout.build(*counts) != layout:
        raise ValueError(f"observation layout {layout} is not one that ObservationLayout.build makes")
    return counts


class MAPPO(PPO):
    """Multi-Agent PPO: a parameter-shared Gaussian actor on each agent's own observation, trained
    with PPO's clipped surrogate against a centralised value that reads the agent's whole arena.

    Paper: "The Surprising Effectiveness of PPO in Cooperative Multi-Agent Games", Yu et al.,
    NeurIPS 2022 Datasets and Benchmarks, https://arxiv.org/abs/2103.01955.
    Original implementation: https://github.com/marlbenchmark/on-policy

    It runs on the parameter-shared VecEnv views of :func:`sb3_roundup.make_vec_env` (arenas of N
    consecutive slots), as GCMSA and MADDPG do; the networks are :class:`~sb3_roundup.policies.mappo.MAPPOPolicy`'s.
    What differs from SB3's PPO, which trains the same agents as independent learners:

    * the value V_i(o_i, o_{-i}) of agent i reads the observations of every agent of its arena at
      that step: the rollout buffer (:class:`ArenaRolloutBuffer`) hands out minibatches of whole
      arena-steps, and rollouts evaluate the value on the VecEnv's slots grouped into arenas;
    * where the time limit cuts an episode, the reward of its last step is bootstrapped with
      ``gamma * V_i`` of the arena's terminal observations, all N together (SB3 bootstraps each
      slot from its own terminal observation alone, which a centralised value cannot use); an
      episode that ends by capture is not bootstrapped;
    * the value learns standardised returns (``policy_kwargs=dict(normalize_value=True)``, the
      default: MAPPO's running mean/std ``ValueNorm``), and ``clip_range_vf`` clips in those units;
    * the actor's and the value's gradients are clipped to ``max_grad_norm`` each, as MAPPO's
      separate actor and critic optimisers do, so a large value gradient never shrinks the actor's;
    * ``batch_size`` counts arena-steps (joint transitions), as GCMSA's and MADDPG's does.

    GAE (``gae_lambda``) is per agent, on its own rewards, with the centralised values. The defaults
    are the block of ``zoo/hyperparams/mappo.yml`` (with 64 arenas).

    :param policy: ``"MlpPolicy"`` (:class:`MAPPOPolicy`) or a subclass.
    :param env: a VecEnv from :func:`sb3_roundup.make_vec_env` (either backend, views included).
    :param learning_rate: Adam's learning rate (a schedule of progress remaining is accepted).
    :param n_steps: VecEnv steps per rollout; a rollout holds ``n_steps * n_arenas`` arena-steps and
        ``n_steps * n_arenas * N`` agent-steps.
    :param batch_size: arena-steps per minibatch (a whole rollout is ``n_steps * n_arenas`` of them).
    :param n_epochs: passes over each rollout.
    :param gamma: discount factor.
    :param gae_lambda: GAE's lambda.
    :param clip_range: PPO's clip of the probability ratio (or a schedule).
    :param clip_range_vf: clip of the value's change from the rollout's, in normalised units (``None``: none).
    :param normalize_advantage: standardise the advantages per minibatch.
    :param ent_coef: weight of the entropy bonus.
    :param vf_coef: weight of the value loss.
    :param max_grad_norm: gradient norm clip, for the actor (with its log std) and the value separately.
    :param target_kl: stop an update's epochs once the approximate KL passes ``1.5 * target_kl`` (``None``: never).
    :param value_warmup: the first rollouts (counted from the model's first step) whose updates train the value
        alone, the actor and its spread held: for an actor carried from another task (``--init-actor``), whose
        fresh value would otherwise steer it with noise (GCMSA's ``critic_warmup``, in rollouts).
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: tensorboard log folder.
    :param policy_kwargs: arguments of :class:`MAPPOPolicy` (``embed_dim``, ``n_heads``, ``net_arch``,
        ``log_std_init``, ``ortho_init``, ``normalize_value``, ...); ``layout_counts`` is set from the env.
    :param verbose: 0 silent, 1 training logs.
    :param seed: random seed.
    :param device: torch device.
    :param _init_setup_model: build the networks at construction (``load`` passes False).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MAPPOPolicy, "MAPPOPolicy": MAPPOPolicy}
    policy: MAPPOPolicy
    rollout_buffer: ArenaRolloutBuffer
    #: No target or anchor actors (on-policy): ``sb3_roundup.zoo.transfer`` copies an ``--init-actor``
    #: into those of the actors that exist.
    actor_target = None
    anchor_actor = None

    def __init__(
        self,
        policy: str | type[MAPPOPolicy],
        env: GymEnv | str | None,
        learning_rate: float | Schedule = 1e-3,
        n_steps: int = 50,
        batch_size: int = 800,
        n_epochs: int = 10,
        gamma: float = 0.98,
        gae_lambda: float = 0.95,
        clip_range: float | Schedule = 0.2,
        clip_range_vf: float | Schedule | None = None,
        normalize_advantage: bool = True,
        ent_coef: float = 0.0,
        vf_coef: float = 0.5,
        max_grad_norm: float = 0.5,
        target_kl: float | None = None,
        value_warmup: int = 0,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if isinstance(env, VecEnv) and not is_vecenv_wrapped(env, VecMonitor):
            env = VecMonitor(env)  # otherwise rollout/ep_rew_mean and success_rate never appear
        if env is not None and not isinstance(env, VecEnv):
            raise ValueError(f"MAPPO needs a VecEnv from sb3_roundup.make_vec_env, got {type(env).__name__}")
        if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 2:
            raise ValueError(f"batch_size={batch_size!r} is invalid: must be an integer >= 2 (arena-steps per minibatch)")
        if isinstance(value_warmup, bool) or not isinstance(value_warmup, int) or value_warmup < 0:
            raise ValueError(f"value_warmup={value_warmup!r} is invalid: must be an integer >= 0 (rollouts)")
        self.value_warmup = value_warmup
        if env is None and _init_setup_model:
            raise ValueError("MAPPO needs a VecEnv from sb3_roundup.make_vec_env: its arenas and observation layout")
        self._env_structure = arena_structure(env) if env is not None else None
        with warnings.catch_warnings():
            # PPO counts the rollout in slots, batch_size here counts arenas: the check that fits is below.
            warnings.filterwarnings("ignore", message="You have specified a mini-batch size")
            super().__init__(
                policy,
                env,  # type: ignore[arg-type]
                learning_rate=learning_rate,
                n_steps=n_steps,
                batch_size=batch_size,
                n_epochs=n_epochs,
                gamma=gamma,
                gae_lambda=gae_lambda,
                clip_range=clip_range,
                clip_range_vf=clip_range_vf,
                normalize_advantage=normalize_advantage,
                ent_coef=ent_coef,
                vf_coef=vf_coef,
                max_grad_norm=max_grad_norm,
                use_sde=False,
                rollout_buffer_class=ArenaRolloutBuffer,
                target_kl=target_kl,
                stats_window_size=stats_window_size,
                tensorboard_log=tensorboard_log,
                policy_kwargs=policy_kwargs,
                verbose=verbose,
                seed=seed,
                device=device,
                _init_setup_model=False,
            )
        if self._env_structure is not None:
            self.n_agents, self.obs_layout = self._env_structure
            self.policy_kwargs = {**self.policy_kwargs, "layout_counts": layout_counts(self.obs_layout)}
        if _init_setup_model:
            self._setup_model()

    # ----------------------------------------------------------------- setup
    def _setup_model(self) -> None:
        counts = self.policy_kwargs["layout_counts"]  # (from the env, or the saved model)
        layout = ObservationLayout.build(*counts)
        if self._env_structure is not None and self._env_structure != (self.n_agents, layout):
            n_agents, shown = self._env_structure
            raise ValueError(
                f"this model was trained with {self.n_agents} agents per arena and observation layout counts "
                f"{tuple(counts)} (uavs, targets, obstacles); the env has {n_agents} agents and {layout_counts(shown)}"
            )
        self.obs_layout = layout
        if self._env_structure is not None:
            self._check_minibatches()
        # Always the arena buffer (a loaded model's saved class is not read: see _excluded_save_params).
        self.rollout_buffer_class = ArenaRolloutBuffer
        self.rollout_buffer_kwargs = {"n_agents": self.n_agents}
        super()._setup_model()

    def _check_minibatches(self) -> None:
        """Warn where ``batch_size`` arena-steps does not divide a rollout (PPO's warning, in arena-steps)."""
        arena_steps = self.n_steps * (self.n_envs // self.n_agents)
        if arena_steps % self.batch_size:
            rest = arena_steps % self.batch_size
            warnings.warn(
                f"batch_size={self.batch_size} arena-steps does not divide a rollout of n_steps x arenas = {arena_steps}: "
                + (
                    f"each epoch ends with a minibatch of {rest}"
                    if self.batch_size < arena_steps
                    else "one minibatch per epoch"
                ),
                stacklevel=3,
            )

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        """SB3's ``set_env``, for an env of the agents and observation layout this model was trained on."""
        if isinstance(env, VecEnv) and not is_vecenv_wrapped(env, VecMonitor):
            env = VecMonitor(env)
        n_agents, layout = arena_structure(env)  # type: ignore[arg-type]
        if (n_agents, layout) != (self.n_agents, self.obs_layout):
            raise ValueError(
                f"this model was trained with {self.n_agents} agents per arena and observation layout counts "
                f"{layout_counts(self.obs_layout)}; the env has {n_agents} agents and {layout_counts(layout)}"
            )
        super().set_env(env, force_reset)

    @property
    def actor(self) -> th.nn.Module:
        """The parameter-shared actor (the Gaussian's mean), which ONNX export and ``--init-actor`` read."""
        return self.policy.actor

    def _excluded_save_params(self) -> list[str]:
        # obs_layout is rebuilt from policy_kwargs' plain layout_counts, the buffer class is always ours:
        # nothing the safe loader (sb3_roundup.zoo.safe_load) would have to unpickle.
        return [*super()._excluded_save_params(), "_env_structure", "obs_layout", "rollout_buffer_class"]

    # ----------------------------------------------------------------- rollouts
    def collect_rollouts(
        self, env: VecEnv, callback: BaseCallback, rollout_buffer: ArenaRolloutBuffer, n_rollout_steps: int
    ) -> bool:  # type: ignore[override]
        """SB3's rollout loop, with the value of each agent computed on its whole arena and the
        truncation bootstrap from the arena's terminal observations (class docstring)."""
        assert self._last_obs is not None, "No previous observation was provided"
        self.policy.set_training_mode(False)
        arenas = (env.num_envs // self.n_agents, self.n_agents)
        low, high = self.action_space.low, self.action_space.high  # type: ignore[union-attr]
        n_steps = 0
        rollout_buffer.reset()
        callback.on_rollout_start()
        while n_steps < n_rollout_steps:
            with th.no_grad():
                obs_tensor = obs_as_tensor(self._last_obs, self.device).view(*arenas, -1)  # type: ignore[arg-type]
                actions, values, log_probs = self.policy(obs_tensor)
            actions = actions.cpu().numpy().reshape(env.num_envs, -1)
            # The Gaussian is unbounded: the env gets its samples clipped, the buffer the samples (as SB3's PPO).
            new_obs, rewards, dones, infos = env.step(np.clip(actions, low, high))
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            n_steps += 1
            rewards = rewards + self.gamma * self._truncation_values(dones, infos, arenas)
            rollout_buffer.add(
                self._last_obs,  # type: ignore[arg-type]
                actions,
                rewards,
                self._last_episode_starts,  # type: ignore[arg-type]
                values.flatten(),
                log_probs.flatten(),
            )
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones
        with th.no_grad():
            values = self.policy.predict_values(obs_as_tensor(new_obs, self.device).view(*arenas, -1))  # type: ignore[arg-type]
        rollout_buffer.compute_returns_and_advantage(last_values=values.flatten(), dones=dones)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _truncation_values(self, dones: np.ndarray, infos: list[dict[str, Any]], arenas: tuple[int, int]) -> np.ndarray:
        """``(n_slots,)``: V_i of the terminal observations of every slot whose episode the time limit cut, else 0.

        An arena's agents end their episodes together, so the value of each reads the arena's N
        terminal observations; a slot of such an arena without one is an error (its arena is broken).
        """
        cut = np.array(
            [bool(d) and bool(info.get("TimeLimit.truncated", False)) for d, info in zip(dones, infos, strict=True)]
        )
        if not cut.any():
            return np.zeros(len(dones), dtype=np.float32)
        n_agents = arenas[1]
        cut_arenas = np.flatnonzero(cut.reshape(arenas).any(axis=1))
        slots = (cut_arenas[:, None] * n_agents + np.arange(n_agents)).reshape(-1)
        missing = [int(s) for s in slots if infos[s].get("terminal_observation") is None]
        if missing:
            raise RuntimeError(
                f"slots {missing} have no terminal_observation while their arena's episode was cut by the time limit: "
                "the agents of an arena must end their episodes together"
            )
        terminal = np.stack([infos[s]["terminal_observation"] for s in slots]).reshape(len(cut_arenas), n_agents, -1)
        with th.no_grad():
            values = self.policy.predict_values(obs_as_tensor(terminal, self.device)).cpu().numpy()
        bootstrap = np.zeros(arenas, dtype=np.float32)
        bootstrap[cut_arenas] = values
        return bootstrap.reshape(-1) * cut

    # ----------------------------------------------------------------- update
    def train(self) -> None:
        """PPO's epochs over the rollout in minibatches of whole arena-steps (class docstring).

        Inside, each agent's attention over its own tokens is folded (:func:`~sb3_roundup.policies.attention.folding`:
        the same function to rounding, with fewer products), as in GCMSA's updates;
        collecting rollouts, acting and evaluating keep the general path."""
        with folding([module for module in self.policy.modules() if isinstance(module, SoftAttention)]):
            self._train_epochs()

    def _train_epochs(self) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        clip_range_vf = None if self.clip_range_vf is None else self.clip_range_vf(self._current_progress_remaining)  # type: ignore[operator]
        norm = self.policy.value_norm
        if norm is not None:
            norm.update(th.as_tensor(self.rollout_buffer.returns, device=self.device))
        logs: dict[str, list[float]] = defaultdict(list)
        actor_params = [*self.policy.actor.parameters(), self.policy.log_std]
        value_params = list(self.policy.value.parameters())
        rollout = self.num_timesteps // (self.n_steps * self.n_envs)  # 1 on the first update
        warming_up = rollout <= self.value_warmup
        continue_training = True
        for epoch in range(self.n_epochs):
            for data in self.rollout_buffer.get(self.batch_size):
                values, log_prob, entropy = self.policy.evaluate_actions(data.observations, data.actions)
                advantages = data.advantages
                if self.normalize_advantage and advantages.numel() > 1:
                    advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
                ratio = th.exp(log_prob - data.old_log_prob)
                policy_loss = -th.min(advantages * ratio, advantages * ratio.clamp(1 - clip_range, 1 + clip_range)).mean()
                target, old = data.returns, data.old_values
                if norm is not None:
                    target, old = norm.normalize(target), norm.normalize(old)
                if clip_range_vf is not None:
                    values = old + (values - old).clamp(-clip_range_vf, clip_range_vf)
                value_loss = F.mse_loss(values, target)
                entropy_loss = -entropy.mean()
                loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
                if warming_up:
                    loss = self.vf_coef * value_loss
                with th.no_grad():
                    log_ratio = log_prob - data.old_log_prob
                    approx_kl = float(((log_ratio.exp() - 1) - log_ratio).mean())
                logs["policy_gradient_loss"].append(policy_loss.item())
                logs["value_loss"].append(value_loss.item())
                logs["entropy_loss"].append(entropy_loss.item())
                logs["clip_fraction"].append(float(((ratio - 1).abs() > clip_range).float().mean()))
                logs["approx_kl"].append(approx_kl)
                logs["loss"].append(loss.item())
                if self.target_kl is not None and approx_kl > 1.5 * self.target_kl:
                    continue_training = False
                    if self.verbose >= 1:
                        print(f"Early stopping at step {epoch} due to reaching max kl: {approx_kl:.2f}")
                    break
                self.policy.optimizer.zero_grad()
                loss.backward()
                logs["actor_grad_norm"].append(float(th.nn.utils.clip_grad_norm_(actor_params, self.max_grad_norm)))
                logs["value_grad_norm"].append(float(th.nn.utils.clip_grad_norm_(value_params, self.max_grad_norm)))
                self.policy.optimizer.step()
            self._n_updates += 1
            if not continue_training:
                break

        for key, values_logged in logs.items():
            self.logger.record(f"train/{key}", float(np.mean(values_logged)))
        buffer = self.rollout_buffer
        self.logger.record("train/explained_variance", explained_variance(buffer.values.flatten(), buffer.returns.flatten()))
        self.logger.record("train/std", self.policy.log_std.exp().mean().item())
        if norm is not None:
            mean, std = norm.mean_std()
            self.logger.record("train/value_norm_mean", float(mean))
            self.logger.record("train/value_norm_std", float(std))
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/value_warmup", int(warming_up))
        self.logger.record("train/clip_range", clip_range)
        if clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)

    def learn(  # type: ignore[override]
        self: SelfMAPPO,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "MAPPO",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfMAPPO:
        """SB3's ``learn``; ``total_timesteps`` counts agent-steps (slots), as SB3 does."""
        return super().learn(total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar)
