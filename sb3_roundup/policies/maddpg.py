"""MADDPG's networks (Eq. 3-5 of the paper): an MLP actor on the local observation and an MLP
centralised critic on the joint observation and action, agent-centred (each agent's own
observation and action first) so that one set of parameters serves every agent."""

from __future__ import annotations

from typing import Any

import torch as th
from torch import nn

from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.policies.base import ActorOutput, CentralisedPolicy, CriticOutput, mlp


class MLPActor(nn.Module):
    """mu(o_i): local observation -> heading rate in [-1, 1]."""

    def __init__(self, obs_dim: int, action_dim: int, net_arch: list[int]) -> None:
        super().__init__()
        self.net = nn.Sequential(mlp(obs_dim, net_arch, action_dim), nn.Tanh())

    def forward(self, obs: th.Tensor, extras: bool = True) -> ActorOutput:
        preactivation = self.net[0](obs)
        actions = self.net[1](preactivation)
        return ActorOutput(actions, preactivation=preactivation) if extras else ActorOutput(actions)


class AgentCentredCritic(nn.Module):
    """Q_i(o_i, a_i, o_others, a_others) for every agent i at once, with ``n_critics`` MLP heads.

    Original MADDPG gives each agent its own critic over the joint observation and action, so agent
    i's own slice is always in the same place for that critic. Sharing one critic must keep that:
    agent i's own (o_i, a_i) comes first, then the other agents' (o_k, a_k) nearest first (by the
    positions in their own observations). Relabelling the agents therefore relabels the Q values
    and nothing else, as with GCMSA's attention critic, and the critic never has to learn from an
    index which slice of its input is its own.
    """

    def __init__(self, layout: ObservationLayout, action_dim: int, n_agents: int, net_arch: list[int], n_critics: int) -> None:
        super().__init__()
        self.n_agents = n_agents
        self.position_columns = [layout.own.start + layout.own.fields.index(f) for f in ("x", "y")]
        in_dim = n_agents * (layout.size + action_dim)
        self.q_networks = nn.ModuleList(mlp(in_dim, net_arch, 1) for _ in range(n_critics))

    def _centred(self, obs: th.Tensor, own_tokens: th.Tensor, peer_tokens: th.Tensor) -> th.Tensor:
        """``(B, N, N * width)``: row i is agent i's ``own_tokens``, then the others' ``peer_tokens``, nearest first."""
        batch, n = obs.shape[:2]
        position = obs[..., self.position_columns]
        distance = th.cdist(position, position)  # (B, N, N)
        others = distance.masked_fill(th.eye(n, dtype=th.bool, device=obs.device), th.inf).argsort(dim=-1)[..., : n - 1]
        width = peer_tokens.shape[-1]
        peers = th.gather(peer_tokens[:, None].expand(batch, n, n, width), 2, others[..., None].expand(batch, n, n - 1, width))
        return th.cat([own_tokens, peers.flatten(start_dim=-2)], dim=-1)

    def forward(self, obs: th.Tensor, actions: th.Tensor, extras: bool = True) -> CriticOutput:
        tokens = th.cat([obs, actions], dim=-1)
        inputs = self._centred(obs, tokens, tokens)
        return CriticOutput([q(inputs) for q in self.q_networks])

    def q_with_own_action(self, obs: th.Tensor, buffer_actions: th.Tensor, own_actions: th.Tensor) -> th.Tensor:
        """Q_i(o, a_1..mu(o_i)..a_N) for every agent i, ``(B, N, 1)``, first head: agent i's stored action is
        replaced by the actor's, the others' are kept (the MADDPG gradient, Eq. 5). Agent i's own
        slot is its own row's first, so one pass serves every i."""
        inputs = self._centred(obs, th.cat([obs, own_actions], dim=-1), th.cat([obs, buffer_actions], dim=-1))
        return self.q_networks[0](inputs)


class MADDPGPolicy(CentralisedPolicy):
    """MADDPG: MLP actor, agent-centred MLP centralised critic.

    :param net_arch: hidden layers, a list for both networks or ``dict(pi=[...], qf=[...])``. Default
        [192, 192]: on roundup-3v1 the critic then has about as many parameters as GCMSA's
        (docs/algorithms.md lists both for every preset).
    :param kwargs: see :class:`~sb3_roundup.policies.base.CentralisedPolicy`.
    """

    def __init__(self, *args: Any, net_arch: list[int] | dict[str, list[int]] | None = None, **kwargs: Any) -> None:
        net_arch = [192, 192] if net_arch is None else net_arch
        self.net_arch = net_arch
        self.actor_arch, self.critic_arch = (
            (net_arch["pi"], net_arch["qf"]) if isinstance(net_arch, dict) else (net_arch, net_arch)
        )
        super().__init__(*args, **kwargs)

    def make_actor(self) -> nn.Module:
        return MLPActor(self.obs_dim, self.action_dim, self.actor_arch).to(self.device)

    def make_critic(self) -> nn.Module:
        return AgentCentredCritic(self.obs_layout, self.action_dim, self.n_agents, self.critic_arch, self.n_critics).to(
            self.device
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "net_arch": self.net_arch}


MlpPolicy = MADDPGPolicy
