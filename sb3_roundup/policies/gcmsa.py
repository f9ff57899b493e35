"""GCMSA's networks (Section 5 of the paper).

Actor, the local perspective (Eq. 20-22, Fig. 6):

* OBI: one shared ReLU encoder per entity type turns each token of the observation (own state
  with wall distances, each target, each teammate, each obstacle) into an embedding; the own
  embedding is h_{-g}.
* MSA: K-head soft attention with h_{-g} as query over the target, teammate and obstacle
  embeddings, masked where a target is not yet known (Eq. 20-21), gives the context x_i.
* MIP: a fully connected head maps [h_{-g}, x_i] to the heading rate (Eq. 22).
* The local goal cognition q(g | o_i) is a diagonal Gaussian computed from [h_{-g}, x_i].

Critic, the global perspective (Eq. 23-24): each agent k's (o_k, a_k) is encoded; agent i's
encoding attends over the other agents' encodings (as in MAAC) and over its target embeddings
(Eq. 23); Q_i is a fully connected head on [e_i, agents' context, targets' context, a_i] (Eq. 24),
with shared parameters for every i. Each (o_k, a_k) is encoded by two layers and a_i also enters
the Q head directly: with a single ReLU layer Q_i was near-monotone in a_i and the actor saturated.
The global goal cognition p(g | o, a) is a diagonal Gaussian from
the same features, and an optional decoder reads the agent's target tokens back from a sample of
it (the p(s_t | g_t) of Eq. 25), which keeps the KL terms from collapsing every latent to one
constant.
"""

from __future__ import annotations

from typing import Any

import torch as th
from torch import nn

from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.policies.attention import SoftAttention, attention_entropy
from sb3_roundup.policies.base import ActorOutput, CentralisedPolicy, CriticOutput, mlp
from sb3_roundup.policies.distributions import GaussianHead


class EntityEncoder(nn.Module):
    """OBI: a shared ReLU encoder for the own token (own state and wall distances, h_{-g}) and one for
    the entity tokens (targets, teammates, obstacles).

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
        own = list(range(layout.own.start, layout.own.stop)) + list(range(layout.walls.start, layout.walls.stop))
        self.register_buffer("entity_index", th.tensor(index, dtype=th.long), persistent=False)
        self.register_buffer("visible_index", th.tensor(visible, dtype=th.long), persistent=False)
        self.register_buffer("own_index", th.tensor(own, dtype=th.long), persistent=False)
        self.n_targets = layout.targets.count
        self.own = nn.Sequential(nn.Linear(len(own), embed_dim), nn.ReLU())
        self.entity = nn.Sequential(nn.Linear(width + len(entity_blocks), embed_dim), nn.ReLU())

    def forward(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """``(own (..., d), entity tokens (..., T, d), visible (..., T))``; the first M tokens are the targets."""
        extended = th.cat([obs, th.zeros_like(obs[..., :1]), th.ones_like(obs[..., :1])], dim=-1)
        tokens = self.entity(extended[..., self.entity_index])  # (..., T, width + 3) -> (..., T, d)
        return self.own(obs[..., self.own_index]), tokens, extended[..., self.visible_index] > 0.5


class GCMSAActor(nn.Module):
    """OBI -> MSA -> MIP, plus the local goal cognition q(g | o_i)."""

    def __init__(
        self, layout: ObservationLayout, action_dim: int, embed_dim: int, n_heads: int, hidden: list[int], latent_dim: int
    ) -> None:
        super().__init__()
        self.encoder = EntityEncoder(layout, embed_dim)
        self.attention = SoftAttention(embed_dim, embed_dim, embed_dim, n_heads)
        self.mip = nn.Sequential(mlp(2 * embed_dim, hidden, action_dim), nn.Tanh())
        self.cognition = GaussianHead(2 * embed_dim, latent_dim, hidden[-1] if hidden else embed_dim)

    def forward(self, obs: th.Tensor, extras: bool = True) -> ActorOutput:
        """Actions, and with ``extras`` the local cognition and attention entropy (targets skip them)."""
        own, tokens, mask = self.encoder(obs)
        context, weights = self.attention(own.unsqueeze(-2), tokens, mask.unsqueeze(-2))
        features = th.cat([own, context.squeeze(-2)], dim=-1)
        if not extras:
            return ActorOutput(self.mip(features))
        return ActorOutput(self.mip(features), self.cognition(features), attention_entropy(weights))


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

    def forward(
        self, obs: th.Tensor, queries: th.Tensor, peers: th.Tensor, entropy: bool
    ) -> tuple[th.Tensor, th.Tensor | None]:
        """``[e_i, context over the other agents, context over the targets]`` ``(B, N, 3d)`` and the mean
        attention entropy; agent i's query is ``queries[:, i]``, the agents it attends to ``peers[:, k != i]``."""
        agent_context, agent_weights = self.agent_attention(queries, peers, bias=self.others_bias)
        target_raw = self.layout.targets.take(obs)  # (B, N, M, 7): agent i's view of the targets
        target_context, target_weights = self.target_attention(
            queries.unsqueeze(-2), self.target_encoder(target_raw), (target_raw[..., self.known_column] > 0.5).unsqueeze(-2)
        )
        features = th.cat([queries, agent_context, target_context.squeeze(-2)], dim=-1)
        if not entropy:
            return features, None
        return features, 0.5 * (attention_entropy(agent_weights) + attention_entropy(target_weights))


class GCMSACritic(nn.Module):
    """Per-agent centralised Q_i(o, a) with attention over the other agents and over the targets,
    ``n_critics`` Q heads on one shared trunk or each on its own, the global goal cognition
    p(g | o, a) on the first trunk's features, and the optional decoder of the agent's target
    tokens from a sample of it."""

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
        decoder: bool,
        share_trunk: bool = True,
    ) -> None:
        super().__init__()
        width = hidden[-1] if hidden else embed_dim
        n_trunks = 1 if share_trunk else n_critics
        self.trunks = nn.ModuleList(
            CriticTrunk(layout, n_agents, action_dim, embed_dim, n_heads, width) for _ in range(n_trunks)
        )
        self.q_heads = nn.ModuleList(mlp(3 * embed_dim + action_dim, hidden, 1) for _ in range(n_critics))
        self.cognition = GaussianHead(3 * embed_dim, latent_dim, width)
        target_size = layout.targets.count * layout.targets.width
        self.decoder = mlp(latent_dim, hidden[-1:], target_size) if decoder else None

    def forward(self, obs: th.Tensor, actions: th.Tensor, extras: bool = True) -> CriticOutput:
        """Q values, and with ``extras`` the global cognition and attention entropy (targets skip them)."""
        features, entropy = [], None
        for k, trunk in enumerate(self.trunks):
            agents = trunk.encode(obs, actions)  # (B, N, d)
            trunk_features, trunk_entropy = trunk(obs, agents, agents, extras and k == 0)
            features.append(trunk_features)
            entropy = trunk_entropy if k == 0 else entropy
        q_values = [q(th.cat([features[k % len(features)], actions], dim=-1)) for k, q in enumerate(self.q_heads)]
        return CriticOutput(q_values, self.cognition(features[0]), entropy) if extras else CriticOutput(q_values)

    def q_with_own_action(self, obs: th.Tensor, buffer_actions: th.Tensor, own_actions: th.Tensor) -> th.Tensor:
        """Q_i(o, a_1..mu(o_i)..a_N) for every agent i, ``(B, N, 1)``, first head (the MADDPG gradient, Eq. 31).

        Replacing a_i only changes agent i's own encoding, so agent i queries with its encoding under
        mu(o_i) while attending over the others' encodings under their stored actions: one pass
        instead of N.
        """
        trunk = self.trunks[0]
        stored, own = trunk.encode(obs, buffer_actions), trunk.encode(obs, own_actions)
        return self.q_heads[0](th.cat([trunk(obs, own, stored, entropy=False)[0], own_actions], dim=-1))

    def decode_targets(self, latent: th.Tensor) -> th.Tensor:
        """The decoder's reconstruction ``(..., M * 7)`` of the agent's target tokens from a latent sample."""
        assert self.decoder is not None, "this critic was built with decoder=False"
        return self.decoder(latent)


class GCMSAPolicy(CentralisedPolicy):
    """The GCMSA actor (OBI, MSA, MIP) and centralised attention critic, with goal cognitions.

    :param embed_dim: size of the entity embeddings and attention values (Eq. 20-21). Default 64
        (with ``net_arch=[128]``: 0.88 mean success on the easy setting over 4 seeds, against 0.60 at
        32 / [64]; docs/algorithms.md).
    :param n_heads: K, attention heads (Eq. 21).
    :param net_arch: hidden layers of the MIP head, the Q heads and the cognition heads (default [128]).
    :param latent_dim: size of the latent goal g (Eq. 25-30).
    :param cognition_decoder: build the decoder that reads the target tokens back from the global
        cognition (DESIGN.md: what keeps the latent from collapsing).
    :param share_critic_trunk: the ``n_critics`` Q heads share one encoder and attention trunk (True),
        or each has its own, as independent critics (False).
    :param kwargs: see :class:`~sb3_roundup.policies.base.CentralisedPolicy`.
    """

    def __init__(
        self,
        *args: Any,
        embed_dim: int = 64,
        n_heads: int = 4,
        net_arch: list[int] | None = None,
        latent_dim: int = 8,
        cognition_decoder: bool = False,
        share_critic_trunk: bool = True,
        **kwargs: Any,
    ) -> None:
        self.embed_dim, self.n_heads, self.latent_dim = embed_dim, n_heads, latent_dim
        self.net_arch = [128] if net_arch is None else list(net_arch)
        self.cognition_decoder = cognition_decoder
        self.share_critic_trunk = share_critic_trunk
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
            self.cognition_decoder,
            self.share_critic_trunk,
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {
            **super()._get_constructor_parameters(),
            "embed_dim": self.embed_dim,
            "n_heads": self.n_heads,
            "net_arch": self.net_arch,
            "latent_dim": self.latent_dim,
            "cognition_decoder": self.cognition_decoder,
            "share_critic_trunk": self.share_critic_trunk,
        }


MlpPolicy = GCMSAPolicy
