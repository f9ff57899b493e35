"""MADDPG's networks (Eq. 3-5 of the paper): an MLP actor on the local observation and an MLP
centralised critic on the joint observation and action, with an agent index as input so one
set of parameters serves every agent."""

from __future__ import annotations

from typing import Any

import torch as th
from torch import nn

from sb3_roundup.policies.base import ActorOutput, CentralisedPolicy, CriticOutput, mlp


class MLPActor(nn.Module):
    """mu(o_i): local observation -> heading rate in [-1, 1]."""

    def __init__(self, obs_dim: int, action_dim: int, net_arch: list[int]) -> None:
        super().__init__()
        self.net = nn.Sequential(mlp(obs_dim, net_arch, action_dim), nn.Tanh())

    def forward(self, obs: th.Tensor, extras: bool = True) -> ActorOutput:
        return ActorOutput(self.net(obs))


class JointMLPCritic(nn.Module):
    """Q_i(o_1..o_N, a_1..a_N, one_hot(i)) for every agent i at once, with ``n_critics`` heads."""

    def __init__(self, obs_dim: int, action_dim: int, n_agents: int, net_arch: list[int], n_critics: int) -> None:
        super().__init__()
        self.n_agents = n_agents
        in_dim = n_agents * (obs_dim + action_dim) + n_agents
        self.q_networks = nn.ModuleList(mlp(in_dim, net_arch, 1) for _ in range(n_critics))
        self.register_buffer("agent_index", th.eye(n_agents), persistent=False)

    def forward(self, obs: th.Tensor, actions: th.Tensor, extras: bool = True) -> CriticOutput:
        batch, n = obs.shape[:2]
        joint = th.cat([obs.reshape(batch, -1), actions.reshape(batch, -1)], dim=-1)
        per_agent = th.cat([joint[:, None, :].expand(batch, n, joint.shape[-1]), self.agent_index.expand(batch, n, n)], dim=-1)
        return CriticOutput([q(per_agent) for q in self.q_networks])

    def q_with_own_action(self, obs: th.Tensor, buffer_actions: th.Tensor, own_actions: th.Tensor) -> th.Tensor:
        """Q_i(o, a_1..mu(o_i)..a_N) for every agent i, ``(B, N, 1)``, first head: agent i's stored action is
        replaced by the actor's, the others' are kept (the MADDPG gradient, Eq. 5)."""
        batch, n = obs.shape[:2]
        eye = th.eye(n, device=obs.device, dtype=obs.dtype)[None, :, :, None]  # (1, i, k, 1)
        joint = eye * own_actions[:, None, :, :] + (1 - eye) * buffer_actions[:, None, :, :]  # (B, i, k, A)
        q = self(obs.repeat_interleave(n, dim=0), joint.reshape(batch * n, n, -1)).q_values[0]
        return q.reshape(batch, n, n)[:, th.arange(n), th.arange(n)][..., None]


class MADDPGPolicy(CentralisedPolicy):
    """MADDPG: MLP actor, MLP centralised critic with an agent index.

    :param net_arch: hidden layers, a list for both networks or ``dict(pi=[...], qf=[...])``.
    :param kwargs: see :class:`~sb3_roundup.policies.base.CentralisedPolicy`.
    """

    def __init__(self, *args: Any, net_arch: list[int] | dict[str, list[int]] | None = None, **kwargs: Any) -> None:
        net_arch = [64, 64] if net_arch is None else net_arch
        self.net_arch = net_arch
        self.actor_arch, self.critic_arch = (
            (net_arch["pi"], net_arch["qf"]) if isinstance(net_arch, dict) else (net_arch, net_arch)
        )
        super().__init__(*args, **kwargs)

    def make_actor(self) -> nn.Module:
        return MLPActor(self.obs_dim, self.action_dim, self.actor_arch).to(self.device)

    def make_critic(self) -> nn.Module:
        return JointMLPCritic(self.obs_dim, self.action_dim, self.n_agents, self.critic_arch, self.n_critics).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "net_arch": self.net_arch}


MlpPolicy = MADDPGPolicy
