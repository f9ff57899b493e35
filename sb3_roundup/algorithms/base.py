"""The machinery GCMSA and MADDPG share: an SB3 off-policy algorithm with a centralised critic.

It reads the arena structure (agents per arena, observation layout) from the VecEnv, stores and
samples whole arenas with :class:`JointReplayBuffer`, and trains a parameter-shared deterministic
actor against a per-agent centralised critic:

* critic: TD loss (Eq. 4 / 27) against ``r_i + gamma (1 - d) min_j Q'_j(o', mu'(o'))``, with
  optional target-policy smoothing, twin Q heads and n-step returns;
* actor: the MADDPG policy gradient (Eq. 5 / 31): for each agent i, Q_i with a_i replaced by
  mu(o_i) and the other agents' actions as stored;
* Polyak-averaged target networks, gradient clipping, delayed actor updates.

Subclasses add loss terms through :meth:`_extra_critic_loss` and :meth:`_extra_actor_loss`.
"""

from __future__ import annotations

import copy
import functools
import io
import pathlib
import warnings
from collections import defaultdict
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecMonitor, is_vecenv_wrapped

from sb3_roundup.algorithms.joint_buffer import JointReplayBuffer, JointReplayBufferSamples
from sb3_roundup.atomic import atomic_file
from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.policies.attention import SoftAttention, attention_entropy, folding
from sb3_roundup.policies.base import ActorOutput, CentralisedPolicy, CriticOutput

SelfCentralised = TypeVar("SelfCentralised", bound="CentralisedOffPolicyAlgorithm")

#: What the losses log during one ``train()`` call, by key: detached 0-d tensors (or numbers), read
#: as numbers once at the end of the call, so that an update makes no device-to-host round trip.
Logs = dict[str, list[th.Tensor | float]]


@th.no_grad()
def polyak_update(params: Iterable[th.Tensor], target_params: Iterable[th.Tensor], tau: float) -> None:
    """SB3's ``polyak_update`` (target = (1 - tau) target + tau param, parameters only) in two
    foreach ops over all tensors instead of two ops per tensor: the same arithmetic, bit for bit."""
    params, target_params = list(params), list(target_params)
    if len(params) != len(target_params):
        raise ValueError(f"{len(params)} parameters but {len(target_params)} target parameters")
    th._foreach_mul_(target_params, 1 - tau)
    th._foreach_add_(target_params, params, alpha=tau)


@contextmanager
def frozen(module: th.nn.Module) -> Iterator[None]:
    """Stop gradients into ``module``'s parameters for a while.

    The actor learns through the critic; with the critic frozen, backward skips the critic's
    weight gradients, which the actor's optimiser would never use (a third of the update's time).
    """
    module.requires_grad_(False)
    try:
        yield
    finally:
        module.requires_grad_(True)


def arena_structure(env: VecEnv) -> tuple[int, ObservationLayout]:
    """Agents per arena and the observation layout of a roundup VecEnv (through any wrappers).

    :raises ValueError: if the env does not say how its slots form arenas, or they cannot.
    """
    current: Any = env
    while True:
        attrs = vars(current)
        if "n_agents" in attrs and "layout" in attrs:
            n_agents, layout = attrs["n_agents"], attrs["layout"]
            break
        if not isinstance(current, VecEnvWrapper):
            raise ValueError(
                f"{type(env).__name__} does not tell how its slots group into arenas (no n_agents / layout): "
                "build it with sb3_roundup.make_vec_env(scenario, n_envs)"
            )
        current = current.venv
    if n_agents < 2:
        raise ValueError(f"a centralised critic needs at least 2 agents per arena; this env has n_agents={n_agents}")
    if env.num_envs % n_agents:
        raise ValueError(
            f"the VecEnv has {env.num_envs} slots, not a multiple of n_agents={n_agents}: they cannot form arenas"
        )
    return n_agents, layout


class CentralisedOffPolicyAlgorithm(OffPolicyAlgorithm):
    """Base of GCMSA and MADDPG; see the subclasses for the parameters' meaning.

    Step counts (``total_timesteps``, ``learning_starts``, ``buffer_size``) are in agent-steps, as
    SB3 counts a VecEnv step of ``n_envs * n_agents`` slots; ``batch_size`` counts joint
    transitions (whole arenas).
    """

    policy: CentralisedPolicy
    #: Policy options of earlier releases, by name: the value that left the networks as they are now.
    retired_policy_kwargs: ClassVar[dict[str, Any]] = {}
    #: Why a retired option, where it was on, cannot be loaded (one line per option, or ``""``).
    retired_because: ClassVar[dict[str, str]] = {}

    def __init__(
        self,
        policy: str | type[CentralisedPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 1_000_000,
        learning_starts: int = 1000,
        batch_size: int = 256,
        tau: float = 0.01,
        gamma: float = 0.95,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        exploration_noise: float = 0.1,
        policy_delay: int = 2,
        target_policy_noise: float = 0.2,
        target_noise_clip: float = 0.5,
        max_grad_norm: float | None = 10.0,
        critic_warmup: int = 0,
        actor_anchor: float = 0.0,
        actor_anchor_steps: int = 0,
        n_steps: int = 1,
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
        if policy_delay < 1:
            raise ValueError(f"policy_delay={policy_delay} is invalid: must be >= 1")
        if not isinstance(critic_warmup, int) or critic_warmup < 0:
            raise ValueError(f"critic_warmup={critic_warmup!r} is invalid: must be an integer >= 0")
        if not actor_anchor >= 0:
            raise ValueError(f"actor_anchor={actor_anchor!r} is invalid: must be a number >= 0")
        if not isinstance(actor_anchor_steps, int) or actor_anchor_steps < 0:
            raise ValueError(f"actor_anchor_steps={actor_anchor_steps!r} is invalid: must be an integer >= 0")
        if not isinstance(n_steps, int) or isinstance(n_steps, bool) or n_steps < 1:
            raise ValueError(f"n_steps={n_steps!r} is invalid: must be an integer >= 1")
        if target_policy_noise < 0 or target_noise_clip < 0:
            raise ValueError(f"target_policy_noise={target_policy_noise}, target_noise_clip={target_noise_clip}: must be >= 0")
        self._env_structure = arena_structure(env) if isinstance(env, VecEnv) else None
        if self._env_structure is None and env is not None:
            raise ValueError(f"{type(self).__name__} needs a VecEnv from sb3_roundup.make_vec_env, got {type(env).__name__}")
        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size,
            learning_starts,
            batch_size,
            tau,
            gamma,
            train_freq,
            gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=JointReplayBuffer,
            replay_buffer_kwargs={},
            policy_kwargs=policy_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
            sde_support=False,
            supported_action_spaces=(spaces.Box,),
            support_multi_env=True,
        )
        self.exploration_noise = exploration_noise
        self.policy_delay = policy_delay
        self.target_policy_noise = target_policy_noise
        self.target_noise_clip = target_noise_clip
        self.max_grad_norm = max_grad_norm
        self.critic_warmup = critic_warmup
        self.actor_anchor, self.actor_anchor_steps = actor_anchor, actor_anchor_steps
        self.n_steps = n_steps  # after SB3's __init__, which sets its own (1: its n-step buffer is not ours)
        self.anchor_actor: th.nn.Module | None = None
        if self._env_structure is not None:
            self.n_agents, self.obs_layout = self._env_structure
        if _init_setup_model:
            self._setup_model()

    # ----------------------------------------------------------------- setup
    def _setup_model(self) -> None:
        self._check_structure(self._env_structure)
        if self.action_noise is None and self.exploration_noise > 0:
            shape = self.action_space.shape
            self.action_noise = NormalActionNoise(np.zeros(shape), self.exploration_noise * np.ones(shape))
        # Rebuilt from the model's own settings: a loaded model may have changed n_steps or gamma.
        kept = {k: v for k, v in self.replay_buffer_kwargs.items() if k not in ("n_agents", "n_steps", "gamma")}
        n_step = {"n_steps": self.n_steps, "gamma": self.gamma} if self.n_steps > 1 else {}
        self.replay_buffer_kwargs = {**kept, "n_agents": self.n_agents, **n_step}
        self.policy_kwargs = {**self.policy_kwargs, "n_agents": self.n_agents, "obs_layout": self.obs_layout}
        with warnings.catch_warnings():
            # SB3 warns that it sets up no n-step buffer for a custom buffer class: ours does it itself.
            warnings.filterwarnings("ignore", message=r"`n_steps=\d+` is ignored")
            super()._setup_model()
        self._create_aliases()
        if self.actor_anchor > 0:
            # A frozen copy of the actor the run starts from (``--init-actor`` loads into it too).
            self.anchor_actor = copy.deepcopy(self.actor).requires_grad_(False).eval()
        networks = [self.policy] if self.anchor_actor is None else [self.policy, self.anchor_actor]
        self._attentions = [module for net in networks for module in net.modules() if isinstance(module, SoftAttention)]

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor
        self.actor_target = self.policy.actor_target
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target

    def _check_structure(self, structure: tuple[int, ObservationLayout] | None) -> None:
        if structure is not None and structure != (self.n_agents, self.obs_layout):
            n_agents, layout = structure
            raise ValueError(
                f"this model was trained with {self.n_agents} agents per arena and observation layout "
                f"{_describe(self.obs_layout)}; "
                f"the env has {n_agents} agents and layout {_describe(layout)}"
            )

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        if isinstance(env, VecEnv) and not is_vecenv_wrapped(env, VecMonitor):
            env = VecMonitor(env)
        self._check_structure(arena_structure(env))
        super().set_env(env, force_reset)

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfCentralised],
        path: str | pathlib.Path | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        **kwargs: Any,
    ) -> SelfCentralised:
        """SB3's ``load``; with an env, first checks that it has the agents and observation layout the
        checkpoint was trained on, and says which differ. Policy options of earlier releases that
        this one no longer has (:attr:`retired_policy_kwargs`) are dropped where they were off, and
        refused, with the reason, where they were on.

        This reads every pickled field of the file (as SB3's ``load`` does): for a file from someone
        else, load it with ``sb3_roundup.zoo.safe_load.load_model_file``, which unpickles nothing."""
        start = path.tell() if isinstance(path, io.BufferedIOBase) else None
        name = getattr(path, "name", path)  # (a file-like's name, in messages)
        data, _, _ = load_from_zip_file(path, device="cpu", custom_objects=custom_objects)
        if start is not None:
            path.seek(start)  # (SB3's load reads the file-like again)
        policy_class = (data or {}).get("policy_class")
        known = tuple(cls.policy_aliases.values())
        if isinstance(policy_class, type) and known and not issubclass(policy_class, known):
            raise ValueError(f"{name} holds a {policy_class.__name__} policy, not one of {cls.__name__}'s")
        saved = dict((data or {}).get("policy_kwargs") or {})
        kept = cls._current_policy_kwargs(saved, name)
        if kept != saved:
            custom_objects = {**(custom_objects or {}), "policy_kwargs": kept}
        if env is not None:
            if isinstance(env, VecEnv) and data is not None and "obs_layout" in data:
                n_agents, layout = arena_structure(env)
                if (n_agents, layout) != (data["n_agents"], data["obs_layout"]):
                    raise ValueError(
                        f"checkpoint {name} was trained with {data['n_agents']} agents per arena and observation layout "
                        f"{_describe(data['obs_layout'])}; the env has {n_agents} agents and layout {_describe(layout)}"
                    )
        model = super().load(path, env, device, custom_objects, print_system_info, force_reset, **kwargs)
        return model  # type: ignore[return-value]

    @classmethod
    def _current_policy_kwargs(cls, saved: dict[str, Any], path: Any) -> dict[str, Any]:
        """``saved`` without the retired options that were off; a ``ValueError`` for one that was on."""
        kept = dict(saved)
        for name, neutral in cls.retired_policy_kwargs.items():
            if name in kept and kept.pop(name) != neutral:
                raise ValueError(
                    f"checkpoint {path} was saved with the policy option {name}={saved[name]!r}, which this release "
                    f"no longer has: {cls.retired_because.get(name, 'it was removed')}"
                )
        return kept

    def learn(  # type: ignore[override]
        self: SelfCentralised,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfCentralised:
        """SB3's ``learn``; ``total_timesteps`` counts agent-steps, tensorboard runs are named after the class."""
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name or type(self).__name__,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def save(
        self,
        path: str | pathlib.Path | io.BufferedIOBase,
        exclude: Iterable[str] | None = None,
        include: Iterable[str] | None = None,
    ) -> None:
        """SB3's ``save`` (a ``.zip`` is appended to a path without suffix), written atomically: to a
        temporary file beside the target, then renamed over it, so an interrupted save never leaves
        a truncated checkpoint in place of a good one."""
        if isinstance(path, io.BufferedIOBase):
            super().save(path, exclude, include)
            return
        with atomic_file(path, "zip") as file:
            super().save(file, exclude, include)

    def save_replay_buffer(self, path: str | pathlib.Path | io.BufferedIOBase) -> None:
        """SB3's ``save_replay_buffer`` (``.pkl`` appended to a path without suffix), written atomically."""
        if isinstance(path, io.BufferedIOBase):
            super().save_replay_buffer(path)
            return
        with atomic_file(path, "pkl") as file:
            super().save_replay_buffer(file)

    def load_replay_buffer(self, path: str | pathlib.Path | io.BufferedIOBase, truncate_last_traj: bool = True) -> None:
        """SB3's ``load_replay_buffer``; the buffer then sums the model's ``n_steps`` with its ``gamma``,
        whatever it summed when it was saved (a ``--trained-agent`` run may change either)."""
        super().load_replay_buffer(path, truncate_last_traj)
        self.replay_buffer.n_steps, self.replay_buffer.gamma = self.n_steps, self.gamma  # type: ignore[union-attr]

    def _excluded_save_params(self) -> list[str]:
        excluded = ["actor", "critic", "actor_target", "critic_target", "anchor_actor", "_env_structure", "_attentions"]
        return [*super()._excluded_save_params(), *excluded]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        anchor = ["anchor_actor"] if self.anchor_actor is not None else []
        return ["policy", "actor.optimizer", "critic.optimizer", *anchor], []

    # ----------------------------------------------------------------- train
    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        logs: Logs = defaultdict(list)
        with folding(self._attentions):  # (acting is left on the general path)
            for _ in range(gradient_steps):
                self._n_updates += 1
                data: JointReplayBufferSamples = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr,assignment]

                critic_loss, critic_output = self._critic_loss(data, logs)
                self._optimise(self.critic, critic_loss)
                logs["critic_loss"].append(critic_loss.detach())

                if self._n_updates <= self.critic_warmup:  # only the critic learns, under a transferred actor
                    polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                elif self._n_updates % self.policy_delay == 0:
                    with frozen(self.critic):
                        actor_loss = self._actor_loss(data, critic_output, logs)
                        self._optimise(self.actor, actor_loss)
                    logs["actor_loss"].append(actor_loss.detach())
                    polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                    polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        for key, mean in _means(logs).items():
            self.logger.record(f"train/{key}", mean)

    def _optimise(self, net: th.nn.Module, loss: th.Tensor) -> None:
        net.optimizer.zero_grad()
        loss.backward()
        if self.max_grad_norm is not None:
            th.nn.utils.clip_grad_norm_(net.parameters(), self.max_grad_norm, foreach=True)
        net.optimizer.step()

    def _td_target(self, data: JointReplayBufferSamples) -> th.Tensor:
        """``r + gamma (1 - done) min_j Q'_j(o', mu'(o') + clipped noise)``, ``(B, N, 1)`` (Eq. 4 / 27);
        with n-step returns, r is the sum over the steps and gamma is ``gamma ** steps summed``."""
        with th.no_grad():
            next_actions = self.actor_target(data.next_observations, extras=False).actions
            if self.target_policy_noise > 0:
                noise = th.randn_like(next_actions) * self.target_policy_noise
                next_actions = (next_actions + noise.clamp(-self.target_noise_clip, self.target_noise_clip)).clamp(-1, 1)
            next_q = functools.reduce(
                th.minimum, self.critic_target(data.next_observations, next_actions, extras=False).q_values
            )
            discount = self.gamma if data.discounts is None else data.discounts
            return data.rewards + (1 - data.dones) * discount * next_q

    def _critic_loss(self, data: JointReplayBufferSamples, logs: Logs) -> tuple[th.Tensor, CriticOutput]:
        """The critic's loss on a batch, and its output (which the actor loss may reuse, detached)."""
        target = self._td_target(data)
        output = self.critic(data.observations, data.actions)
        td_loss = sum(F.mse_loss(q, target) for q in output.q_values)
        assert isinstance(td_loss, th.Tensor)
        logs["td_loss"].append(td_loss.detach())
        logs["q_values"].append(output.q_values[0].detach().mean())
        if output.attention_weights is not None and self._unlogged("critic_attention_entropy", logs):
            entropies = [attention_entropy(weights) for weights in output.attention_weights]
            logs["critic_attention_entropy"].append(th.stack(entropies).mean())
        return td_loss + self._extra_critic_loss(data, output, logs), output

    def _actor_loss(self, data: JointReplayBufferSamples, critic_output: CriticOutput, logs: Logs) -> th.Tensor:
        own = self.actor(data.observations)
        q_own = self.critic.q_with_own_action(data.observations, data.actions, own.actions)
        pg_loss = -q_own.mean()
        logs["pg_loss"].append(pg_loss.detach())
        if own.attention_weights is not None and self._unlogged("attention_entropy", logs):
            logs["attention_entropy"].append(attention_entropy(own.attention_weights))
        loss = pg_loss + self._extra_actor_loss(data, own, critic_output, logs)
        return loss if self.anchor_actor is None else loss + self._anchor_loss(data, own, logs)

    def _unlogged(self, key: str, logs: Logs) -> bool:
        """Whether ``train/{key}`` has no value yet in the logs' current row, nor in this ``train()``
        call's ``logs``. Diagnostics that no loss needs (attention entropies, latent spread) are
        computed only then, once per row: SB3's logger keeps one value per key until it dumps the
        row, so computing them at every update would only overwrite them."""
        logger = getattr(self, "_logger", None)  # none before learn() sets it up
        return key not in logs and (logger is None or f"train/{key}" not in logger.name_to_value)

    def _anchor_loss(self, data: JointReplayBufferSamples, own: ActorOutput, logs: Logs) -> th.Tensor:
        """``actor_anchor`` (decayed) times the mean squared distance from the starting actor's actions."""
        assert self.anchor_actor is not None, "the anchor exists only with actor_anchor > 0"
        weight = self.actor_anchor
        if self.actor_anchor_steps > 0:
            weight *= max(0.0, 1.0 - (self._n_updates - self.critic_warmup) / self.actor_anchor_steps)
        logs["anchor_weight"].append(weight)
        if weight == 0:
            return th.zeros((), device=self.device)
        with th.no_grad():
            anchored = self.anchor_actor(data.observations, extras=False).actions
        distance = F.mse_loss(own.actions, anchored)
        logs["anchor_loss"].append(distance.detach())
        return weight * distance

    def _extra_critic_loss(self, data: JointReplayBufferSamples, output: CriticOutput, logs: Logs) -> th.Tensor:
        return th.zeros((), device=self.device)

    def _extra_actor_loss(
        self, data: JointReplayBufferSamples, own: ActorOutput, critic_output: CriticOutput, logs: Logs
    ) -> th.Tensor:
        return th.zeros((), device=self.device)


def _means(logs: Logs) -> dict[str, float]:
    """Each key's mean over the call's updates, in double precision (as ``np.mean`` of the numbers),
    read back from the device in one transfer."""
    means = [th.stack([th.as_tensor(v, dtype=th.float64) for v in values]).mean() for values in logs.values()]
    return dict(zip(logs, th.stack(means).tolist(), strict=True)) if means else {}


def _describe(layout: ObservationLayout) -> str:
    return ", ".join(f"{block.name} {block.count}x{block.width}" for block in layout.blocks) + f" ({layout.size} values)"
