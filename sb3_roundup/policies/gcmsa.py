"""GCMSA's networks (Section 5 of the paper).

Actor, the local perspective (Eq. 20-22, Fig. 6):

* OBI: one shared ReLU encoder per entity type turns each token of the observation (own state
  with wall distances, each target, each teammate, each obstacle) into an embedding; the own
  embedding is h_{-g}.
* MSA: K-head soft attention with h_{-g} as query over the target, teammate and obstacle
  embeddings, masked where a target is not yet known (Eq. 20-21), gives the context x_i.
* The local goal cognition q(g | o_i) is a diagonal Gaussian computed from [h_{-g}, x_i].
* MIP: a fully connected head maps [h_{-g}, g_i] to the heading rate (Eq. 22), where g_i is the
  mean of q(g | o_i). The attention's context reaches the action only through the cognition, so
  the cognition must carry what the UAV needs to know about targets and teammates, and the
  consistency losses shape what it does (docs/algorithms.md: where this differs from the paper).

The actor reads every token it is given: which targets and teammates a UAV attends to is learnt,
not chosen by the network. A hand-written reduction of a larger preset to a smaller layout is an
observation view in front of the policy (``sb3_roundup.env.views``), available to every algorithm.

Critic, the global perspective (Eq. 23-24): each agent k's (o_k, a_k) is encoded; agent i's
encoding attends over the other agents' encodings (as in MAAC) and over its target embeddings
(Eq. 23); the global goal cognition p(g | o, a) is a diagonal Gaussian from [e_i, agents' context,
targets' context], and Q_i is a fully connected head on [e_i, g_i, a_i] (Eq. 24), g_i the mean of
p(g | o, a), with shared parameters for every i. The ``n_critics`` Q heads share one trunk. Each
(o_k, a_k) is encoded by two layers and a_i also enters the Q head directly: with a single ReLU
layer Q_i was near-monotone in a_i and the actor saturated.
"""

from __future__ import annotations

from typing import Any

import torch as th
import torch.nn.functional as F
from torch import nn

from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.policies.attention import SoftAttention
from sb3_roundup.policies.base import ActorOutput, CentralisedPolicy, CriticOutput, mlp
from sb3_roundup.policies.distributions import GaussianHead


class EntityEncoder(nn.Module):
    """OBI: a shared ReLU encoder for the own token (own state and wall distances, and the searched
    ground where the layout has it; h_{-g}) and one for the entity tokens (targets, teammates, obstacles).

    Entity tokens of every type are gathered from the flat observation in one indexing step into
    a common width: the type's fields, zero-padded, then a one-hot of the type. One linear layer on
    that is one encoder per type (each type has its own weight columns) at the cost of one.
    """

    def __init__(self, layout: ObservationLayout, embed_dim: int) -> None:
        super().__init__()
        entity_blocks = (layout.targets, layout.teammates, layout.obstacles)
        width = max(block.width for block in entity_blocks)
        zero, one = layout.size, layout.size + 1  # two constant columns appended to the observation
        index, visible = [], []
        for kind, block in enumerate(entity_blocks):
            for token in range(block.count):
                fields = [block.start + token * block.width + f for f in range(block.width)]
                flags = [one if k == kind else zero for k in range(len(entity_blocks))]
                index.append(fields + [zero] * (width - block.width) + flags)
                known = block.start + token * block.width + layout.field_index("targets", "known")
                visible.append(known if block is layout.targets else one)  # only targets can be unseen
        own_blocks = [layout.own, layout.walls] + ([] if layout.search is None else [layout.search])
        own = [column for block in own_blocks for column in range(block.start, block.stop)]
        self.register_buffer("entity_index", th.tensor(index, dtype=th.long), persistent=False)
        self.register_buffer("visible_index", th.tensor(visible, dtype=th.long), persistent=False)
        self.register_buffer("own_index", th.tensor(own, dtype=th.long), persistent=False)
        self.register_buffer("constant_columns", th.tensor([0.0, 1.0]), persistent=False)  # the zero and the one
        self.n_targets = layout.targets.count
        self.own = nn.Sequential(nn.Linear(len(own), embed_dim), nn.ReLU())
        self.entity = nn.Sequential(nn.Linear(width + len(entity_blocks), embed_dim), nn.ReLU())

    def forward(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """``(own (..., d), entity tokens (..., T, d), visible (..., T))``; the first M tokens are the targets."""
        extended = th.cat([obs, self.constant_columns.expand(*obs.shape[:-1], 2)], dim=-1)
        # index_select, not obs[..., index]: the same gather at a third of the cost of advanced indexing.
        fields = extended.index_select(-1, self.entity_index.flatten()).unflatten(-1, self.entity_index.shape)
        tokens = self.entity(fields)  # (..., T, width + 3) -> (..., T, d)
        own = self.own(obs.index_select(-1, self.own_index))
        return own, tokens, extended.index_select(-1, self.visible_index) > 0.5


class GCMSAActor(nn.Module):
    """OBI -> MSA -> local goal cognition q(g | o_i) -> MIP."""

    def __init__(
        self, layout: ObservationLayout, action_dim: int, embed_dim: int, n_heads: int, hidden: list[int], latent_dim: int
    ) -> None:
        super().__init__()
        self.encoder = EntityEncoder(layout, embed_dim)
        self.attention = SoftAttention(embed_dim, embed_dim, embed_dim, n_heads)
        self.cognition = GaussianHead(2 * embed_dim, latent_dim, hidden[-1] if hidden else embed_dim)
        self.mip = nn.Sequential(mlp(embed_dim + latent_dim, hidden, action_dim), nn.Tanh())

    def forward(self, obs: th.Tensor, extras: bool = True) -> ActorOutput:
        """Actions, and with ``extras`` the local cognition and attention entropy (targets skip them)."""
        own, tokens, mask = self.encoder(obs)
        context, weights = self.attention(own.unsqueeze(-2), tokens, mask.unsqueeze(-2))
        cognition = self.cognition(th.cat([own, context.squeeze(-2)], dim=-1))
        preactivation = self.mip[0](th.cat([own, cognition.mean], dim=-1))
        actions = self.mip[1](preactivation)
        return ActorOutput(actions, cognition, weights, preactivation) if extras else ActorOutput(actions)

    def act(self, own: th.Tensor, latent: th.Tensor) -> th.Tensor:
        """MIP: the action from the own embedding h_{-g} and a latent goal."""
        return self.mip(th.cat([own, latent], dim=-1))


class CriticTrunk(nn.Module):
    """The critic's features (Eq. 23): each agent's (o_k, a_k) encoded, agent i's encoding attending over
    the other agents' encodings (as in MAAC) and over its target embeddings."""

    def __init__(self, layout: ObservationLayout, n_agents: int, action_dim: int, embed_dim: int, n_heads: int, hidden: int):
        super().__init__()
        self.layout = layout
        # Two layers: with one, every unit is monotone in the action and Q_i can hardly peak inside [-1, 1].
        self.agent_encoder = nn.Sequential(mlp(layout.size + action_dim, [hidden], embed_dim), nn.ReLU())
        self.target_encoder = nn.Sequential(nn.Linear(layout.targets.width, embed_dim), nn.ReLU())
        self.agent_attention = SoftAttention(embed_dim, embed_dim, embed_dim, n_heads)
        self.target_attention = SoftAttention(embed_dim, embed_dim, embed_dim, n_heads)
        self.known_column = layout.field_index("targets", "known")
        self.register_buffer("others_bias", th.eye(n_agents) * -1e9, persistent=False)  # agent i attends over k != i

    def encode(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Each agent's (o_k, a_k) encoding ``(B, N, d)``."""
        return self.agent_encoder(th.cat([obs, actions], dim=-1))

    def encode_twice(self, obs: th.Tensor, stored: th.Tensor, own: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """:meth:`encode` under two sets of actions on the same observations, to rounding.

        The first layer is split, W [o; a] + b = (W_o o + b) + W_a a: the observations' share is
        computed once for both, and a backward pass into ``own`` computes the gradient of the
        actions' columns alone, not of the whole input.
        """
        first, hidden_and_out = self.agent_encoder[0][0], self.agent_encoder[0][1:]
        w_obs, w_act = first.weight.split([obs.shape[-1], stored.shape[-1]], dim=1)
        shared = F.linear(obs, w_obs, first.bias)
        return tuple(self.agent_encoder[1](hidden_and_out(shared + F.linear(a, w_act))) for a in (stored, own))  # type: ignore[return-value]

    def forward(self, obs: th.Tensor, queries: th.Tensor, peers: th.Tensor) -> tuple[th.Tensor, tuple[th.Tensor, th.Tensor]]:
        """``[e_i, context over the other agents, context over the targets]`` ``(B, N, 3d)`` and the two
        attentions' weights; agent i's query is ``queries[:, i]``, the agents it attends to ``peers[:, k != i]``."""
        agent_context, agent_weights = self.agent_attention(queries, peers, bias=self.others_bias)
        target_raw = self.layout.targets.take(obs)  # (B, N, M, 7): agent i's view of the targets
        target_context, target_weights = self.target_attention(
            queries.unsqueeze(-2), self.target_encoder(target_raw), (target_raw[..., self.known_column] > 0.5).unsqueeze(-2)
        )
        features = th.cat([queries, agent_context, target_context.squeeze(-2)], dim=-1)
        return features, (agent_weights, target_weights)


class GCMSACritic(nn.Module):
    """Per-agent centralised Q_i(o, a) with attention over the other agents and over the targets:
    ``n_critics`` Q heads on one shared trunk, each reading [e_i, g_i, a_i], and the global goal
    cognition p(g | o, a) on the trunk's features."""

    def __init__(
        self,
        layout: ObservationLayout,
        n_agents: int,
        action_dim: int,
        embed_dim: int,
        n_heads: int,
        hidden: list[int],
        latent_dim: int,
        n_critics: int,
    ) -> None:
        super().__init__()
        self.embed_dim = embed_dim
        width = hidden[-1] if hidden else embed_dim
        self.trunk = CriticTrunk(layout, n_agents, action_dim, embed_dim, n_heads, width)
        self.q_heads = nn.ModuleList(mlp(embed_dim + latent_dim + action_dim, hidden, 1) for _ in range(n_critics))
        self.cognition = GaussianHead(3 * embed_dim, latent_dim, width)
        self._register_load_state_dict_pre_hook(_rename_first_trunk)

    def forward(self, obs: th.Tensor, actions: th.Tensor, extras: bool = True) -> CriticOutput:
        """Q values, and with ``extras`` the global cognition and the trunk's attention weights (targets skip them)."""
        features, weights = self.trunk(obs, *(2 * [self.trunk.encode(obs, actions)]))
        cognition = self.cognition(features)
        q_input = self._q_input(features, cognition.mean, actions)
        q_values = [q(q_input) for q in self.q_heads]
        return CriticOutput(q_values, cognition, weights) if extras else CriticOutput(q_values)

    def _q_input(self, features: th.Tensor, latent: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """What the Q heads read: [e_i, g_i, a_i]."""
        return th.cat([features[..., : self.embed_dim], latent, actions], dim=-1)

    def q_with_own_action(self, obs: th.Tensor, buffer_actions: th.Tensor, own_actions: th.Tensor) -> th.Tensor:
        """Q_i(o, a_1..mu(o_i)..a_N) for every agent i, ``(B, N, 1)``, first head (the MADDPG gradient, Eq. 31).

        Replacing a_i only changes agent i's own encoding, so agent i queries with its encoding under
        mu(o_i) while attending over the others' encodings under their stored actions: one pass
        instead of N.
        """
        stored, own = self.trunk.encode_twice(obs, buffer_actions, own_actions)
        features = self.trunk(obs, own, stored)[0]
        return self.q_heads[0](self._q_input(features, self.cognition(features).mean, own_actions))


def _rename_first_trunk(state_dict: dict[str, Any], prefix: str, *args: Any) -> None:
    """Checkpoints of earlier releases kept the trunk as ``trunks.0``: read it as ``trunk``."""
    old = f"{prefix}trunks.0."
    for key in [k for k in state_dict if k.startswith(old)]:
        state_dict[f"{prefix}trunk.{key[len(old) :]}"] = state_dict.pop(key)


class GCMSAPolicy(CentralisedPolicy):
    """The GCMSA actor (OBI, MSA, MIP) and centralised attention critic, with goal cognitions.

    :param embed_dim: size of the entity embeddings and attention values (Eq. 20-21). Default 64
        (with ``net_arch=[128]``; docs/algorithms.md, "Network sizes").
    :param n_heads: K, attention heads (Eq. 21).
    :param net_arch: hidden layers of the MIP head, the Q heads and the cognition heads (default [128]).
    :param latent_dim: size of the latent goal g (Eq. 25-30).
    :param kwargs: see :class:`~sb3_roundup.policies.base.CentralisedPolicy`.
    """

    def __init__(
        self,
        *args: Any,
        embed_dim: int = 64,
        n_heads: int = 4,
        net_arch: list[int] | None = None,
        latent_dim: int = 8,
        **kwargs: Any,
    ) -> None:
        self.embed_dim, self.n_heads, self.latent_dim = embed_dim, n_heads, latent_dim
        self.net_arch = [128] if net_arch is None else list(net_arch)
        super().__init__(*args, **kwargs)

    def make_actor(self) -> nn.Module:
        return GCMSAActor(self.obs_layout, self.action_dim, self.embed_dim, self.n_heads, self.net_arch, self.latent_dim)

    def make_critic(self) -> nn.Module:
        return GCMSACritic(
            self.obs_layout,
            self.n_agents,
            self.action_dim,
            self.embed_dim,
            self.n_heads,
            self.net_arch,
            self.latent_dim,
            self.n_critics,
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {
            **super()._get_constructor_parameters(),
            "embed_dim": self.embed_dim,
            "n_heads": self.n_heads,
            "net_arch": self.net_arch,
            "latent_dim": self.latent_dim,
        }


MlpPolicy = GCMSAPolicy
