"""What GCMSA's and MADDPG's policies share: a parameter-shared actor, a centralised critic, targets.

The actor maps one agent's observation ``(..., obs_dim)`` to its heading rate, so ``predict`` on
the flat VecEnv slots is decentralised execution: each slot uses only its own observation. The
critic takes a whole arena, observations ``(B, N, obs_dim)`` and actions ``(B, N, act_dim)``, and
returns one Q value per agent for each of its ``n_critics`` heads.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.policies.distributions import Gaussian


class ActorOutput(NamedTuple):
    """Actions ``(..., act_dim)`` in [-1, 1], the local goal cognition q(g | o_i) if the actor has one,
    the weights of its attention ``(..., 1, K, T)`` if it attends, and the actions before the final tanh
    (all three only when called with ``extras=True``)."""

    actions: th.Tensor
    cognition: Gaussian | None = None
    attention_weights: th.Tensor | None = None
    preactivation: th.Tensor | None = None


class CriticOutput(NamedTuple):
    """Q values, one ``(B, N, 1)`` tensor per critic head, the global goal cognition p(g | o, a) if the
    critic has one, and the weights of each of its attention blocks if it attends (both only with
    ``extras=True``)."""

    q_values: list[th.Tensor]
    cognition: Gaussian | None = None
    attention_weights: tuple[th.Tensor, ...] | None = None


def mlp(in_dim: int, hidden: list[int], out_dim: int, activation: type[nn.Module] = nn.ReLU) -> nn.Sequential:
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_dim, width), activation()]
        in_dim = width
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class CentralisedPolicy(BasePolicy):
    """Actor, centralised critic and their target copies, for N agents sharing parameters.

    Subclasses build the networks in :meth:`make_actor` and :meth:`make_critic`.

    :param observation_space: one agent's observation space.
    :param action_space: one agent's action space (a Box in [-1, 1]).
    :param lr_schedule: learning rate schedule.
    :param n_agents: N, agents per arena.
    :param obs_layout: where each entity token sits in the observation.
    :param n_critics: number of Q heads (2 gives TD3's clipped double Q; 1 is the paper's critic).
    :param optimizer_class: optimiser for actor and critic.
    :param optimizer_kwargs: extra optimiser arguments.
    """

    actor: nn.Module
    actor_target: nn.Module
    critic: nn.Module
    critic_target: nn.Module

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        n_agents: int,
        obs_layout: ObservationLayout,
        n_critics: int = 2,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(
            observation_space,
            action_space,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=True,
        )
        if obs_layout.size != observation_space.shape[0]:
            raise ValueError(
                f"obs_layout has {obs_layout.size} values but the observation space has shape {observation_space.shape}"
            )
        if n_critics < 1:
            raise ValueError(f"n_critics={n_critics} is invalid: must be >= 1")
        self.n_agents = n_agents
        self.obs_layout = obs_layout
        self.n_critics = n_critics
        self.obs_dim = observation_space.shape[0]
        self.action_dim = action_space.shape[0]
        self._build(lr_schedule)

    def make_actor(self) -> nn.Module:
        raise NotImplementedError

    def make_critic(self) -> nn.Module:
        raise NotImplementedError

    def _build(self, lr_schedule: Schedule) -> None:
        self.actor, self.actor_target = self.make_actor(), self.make_actor()
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.critic, self.critic_target = self.make_critic(), self.make_critic()
        self.critic_target.load_state_dict(self.critic.state_dict())
        kwargs = dict(self.optimizer_kwargs)
        if issubclass(self.optimizer_class, th.optim.Adam | th.optim.AdamW) and "foreach" not in kwargs:
            # One kernel per parameter for the whole Adam step, not a dozen ops per step over all of them.
            kwargs.setdefault("fused", True)
        self.actor.optimizer = self.optimizer_class(self.actor.parameters(), lr=lr_schedule(1), **kwargs)
        self.critic.optimizer = self.optimizer_class(self.critic.parameters(), lr=lr_schedule(1), **kwargs)
        self.actor_target.train(False)
        self.critic_target.train(False)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            n_agents=self.n_agents,
            obs_layout=self.obs_layout,
            n_critics=self.n_critics,
            lr_schedule=self._dummy_schedule,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._predict(obs, deterministic=deterministic)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        # Deterministic policy: exploration noise is added by the algorithm, as in TD3.
        return self.actor(observation, extras=False).actions

    def set_training_mode(self, mode: bool) -> None:
        self.actor.train(mode)
        self.critic.train(mode)
        self.training = mode
