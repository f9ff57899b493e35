"""GCMSA's networks (Section 5 of the paper).

Actor, the local perspective (Eq. 20-22, Fig. 6):

* OBI: one shared ReLU encoder per entity type turns each token of the observation (own state
  with wall distances, each target, each teammate, each obstacle) into an embedding; the own
  embedding is h_{-g}.
* MSA: K-head soft attention with h_{-g} as query over the target, teammate and obstacle
  embeddings, masked where a target is not yet known (Eq. 20-21), gives the context x_i.
* The local goal cognition q(g | o_i) is a diagonal Gaussian computed from [h_{-g}, x_i].
* MIP: a fully connected head maps [h_{-g}, g_i] to the heading rate (Eq. 22), where g_i is the
  mean of q(g | o_i) (with ``cognition_sampling``, a reparameterised sample of it while training).
  The attention's context reaches the action only through the cognition, so the cognition must
  carry what the UAV needs to know about targets and teammates, and the consistency losses shape
  what it does. (``cognition_on_path=False`` gives the head [h_{-g}, x_i] and leaves the
  cognition a side output, as in sb3-roundup 0.1.)
* Optional (``nearest_target_only``, off by default): the MSA sees only the nearest known target,
  the other targets masked as if unknown. A soft attention over two targets blends them, and an
  actor trained on one target then steers between two (docs/results.md, "Two targets at once");
  the teammates and obstacles are attended as before.
* Optional (``nearest_teammates``, all by default): the MSA sees only the k nearest teammates,
  the others masked. Soft attention averages over what it sees, so an actor trained with three
  teammates reads seven as a diluted context; with its k at stage 1's count, a roundup-4v1 actor
  rounds up both targets of roundup-8v2 more often (docs/results.md, "As many teammates as it learnt with").
* Optional (``pursuit_capacity``, no limit by default): while some target is still to be found,
  a known target is masked out for a UAV that has that many teammates nearer to it; a UAV left
  with no target attends to none and so searches, as it learnt to at the start of its episodes.
  With 4, a roundup-4v1 actor's team goes after the first target four at a time and the rest
  look for the second (docs/results.md, "Four after a target, the rest searching").
* Optional (``length_scale``, 1 by default): the actor multiplies the observation's lengths
  (positions, distances, radii, wall distances; all over the arena's side) by this factor and
  clips them to [-1, 1] before reading them. 1.6 shows a 4 km arena in a 2.5 km arena's units,
  so that an actor trained in 2.5 km sees the capture ring, speeds and gaps at the sizes it
  learnt them (docs/results.md, "The arena's scale").

Critic, the global perspective (Eq. 23-24): each agent k's (o_k, a_k) is encoded; agent i's
encoding attends over the other agents' encodings (as in MAAC) and over its target embeddings
(Eq. 23); the global goal cognition p(g | o, a) is a diagonal Gaussian from [e_i, agents' context,
targets' context], and Q_i is a fully connected head on [e_i, g_i, a_i] (Eq. 24), g_i the mean of
p(g | o, a) (or a sample, as the actor's), with shared parameters for every i (with
``cognition_on_path=False``: on [e_i, agents' context, targets' context, a_i]). Each (o_k, a_k) is
encoded by two layers and a_i also enters the Q head directly: with a single ReLU layer Q_i was
near-monotone in a_i and the actor saturated. An optional decoder reads the agent's target tokens
back from a sample of the global cognition (the p(s_t | g_t) of Eq. 25).
"""

from __future__ import annotations

from typing import Any

import torch as th
from torch import nn

from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.policies.attention import SoftAttention
from sb3_roundup.policies.base import ActorOutput, CentralisedPolicy, CriticOutput, mlp
from sb3_roundup.policies.distributions import Gaussian, GaussianHead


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


#: The observation's fields that are lengths over the arena's side (the own x, y are positions in it).
LENGTH_FIELDS = frozenset({"west", "east", "south", "north", "dx", "dy", "distance", "surface_distance", "radius"})


def length_factors(layout: ObservationLayout, factor: float) -> th.Tensor:
    """A ``(layout.size,)`` vector that is ``factor`` at the observation's lengths (walls' distances;
    targets', teammates' and obstacles' dx, dy and distance; obstacles' radius) and 1 elsewhere."""
    scale = th.ones(layout.size)
    for block in layout.blocks:
        if block.name == "own":
            continue
        for column, name in enumerate(block.fields):
            if name in LENGTH_FIELDS:
                scale[block.start + column : block.stop : block.width] = factor
    return scale


def acting_latent(cognition: Gaussian, sample: bool) -> th.Tensor:
    """The latent a network acts on: the cognition's mean, or a reparameterised sample of it."""
    return cognition.rsample() if sample else cognition.mean


def _check_count(name: str, value: int | None, none_means: str) -> None:
    """Refuse anything but ``None`` or an integer >= 1 (a bool is not a count), naming the value."""
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        raise ValueError(f"{name}={value!r} is invalid: must be None ({none_means}) or an integer >= 1")


class GCMSAActor(nn.Module):
    """OBI -> MSA -> local goal cognition q(g | o_i) -> MIP (``on_path``), or OBI -> MSA -> MIP with
    the cognition beside it."""

    def __init__(
        self,
        layout: ObservationLayout,
        action_dim: int,
        embed_dim: int,
        n_heads: int,
        hidden: list[int],
        latent_dim: int,
        on_path: bool = True,
        sampling: bool = False,
        nearest_target_only: bool = False,
        length_scale: float = 1.0,
        nearest_teammates: int | None = None,
        pursuit_capacity: int | None = None,
    ) -> None:
        super().__init__()
        if not length_scale > 0:
            raise ValueError(f"length_scale={length_scale} is invalid: must be > 0")
        _check_count("nearest_teammates", nearest_teammates, "all")
        _check_count("pursuit_capacity", pursuit_capacity, "no limit")
        self.on_path, self.sampling = on_path, sampling
        self.encoder = EntityEncoder(layout, embed_dim)
        self.length_scale = length_scale
        self.register_buffer("length_factors", length_factors(layout, length_scale), persistent=False)
        self.targets, self.distance_column = layout.targets, layout.field_index("targets", "distance")
        self.nearest_target_only = nearest_target_only and layout.targets.count > 1
        self.teammates, self.teammate_distance_column = layout.teammates, layout.field_index("teammates", "distance")
        seen_all = nearest_teammates is None or nearest_teammates >= layout.teammates.count
        self.nearest_teammates = None if seen_all else nearest_teammates
        # One target leaves nothing to find once it is known; a capacity above the teammates' count never binds.
        binds = pursuit_capacity is not None and layout.targets.count > 1 and pursuit_capacity <= layout.teammates.count
        self.pursuit_capacity = pursuit_capacity if binds else None
        self.known_column, self.caught_column = layout.field_index("targets", "known"), layout.field_index("targets", "caught")
        assert layout.field_index("targets", "dy") == layout.field_index("teammates", "dy") == 1, "dx, dy lead both tokens"
        # earlier[l, j]: on equal distances teammate l comes before teammate j (the lower index first).
        earlier = th.ones(layout.teammates.count, layout.teammates.count, dtype=th.bool).triu(1)
        self.register_buffer("teammate_tie_order", earlier, persistent=False)
        self.attention = SoftAttention(embed_dim, embed_dim, embed_dim, n_heads)
        self.cognition = GaussianHead(2 * embed_dim, latent_dim, hidden[-1] if hidden else embed_dim)
        self.mip = nn.Sequential(mlp(embed_dim + (latent_dim if on_path else embed_dim), hidden, action_dim), nn.Tanh())

    def forward(self, obs: th.Tensor, extras: bool = True) -> ActorOutput:
        """Actions, and with ``extras`` the local cognition and attention entropy (targets skip them)."""
        own, tokens, mask = self.encoder(self.seen(obs))
        if self.pursuit_capacity is not None:
            mask = self._pursuit_capacity(obs, mask)
        if self.nearest_target_only:
            mask = self._nearest_target(obs, mask)  # on the unclipped distances
        if self.nearest_teammates is not None:
            mask = self._nearest_teammates(obs, mask)
        context, weights = self.attention(own.unsqueeze(-2), tokens, mask.unsqueeze(-2))
        features = th.cat([own, context.squeeze(-2)], dim=-1)
        if not self.on_path:
            cognition = self.cognition(features) if extras else None
            head_input = features
        else:
            cognition = self.cognition(features)
            head_input = th.cat([own, acting_latent(cognition, self.sampling and self.training)], dim=-1)
        preactivation = self.mip[0](head_input)
        actions = self.mip[1](preactivation)
        return ActorOutput(actions, cognition, weights, preactivation) if extras else ActorOutput(actions)

    def seen(self, obs: th.Tensor) -> th.Tensor:
        """The observation as the encoder reads it: with ``length_scale``, every length times it, clipped to [-1, 1]."""
        return obs if self.length_scale == 1.0 else (obs * self.length_factors).clamp(-1.0, 1.0)

    def _nearest_target(self, obs: th.Tensor, mask: th.Tensor) -> th.Tensor:
        """``mask`` with every visible target but the nearest one (the first, on a tie) masked out."""
        m = self.targets.count
        distance = self.targets.take(obs)[..., self.distance_column]  # (..., M)
        visible = mask[..., :m]
        nearest = th.where(visible, distance, th.full_like(distance, th.inf)).argmin(dim=-1, keepdim=True)
        only = visible & (th.arange(m, device=obs.device) == nearest)
        return th.cat([only, mask[..., m:]], dim=-1)

    def _pursuit_capacity(self, obs: th.Tensor, mask: th.Tensor) -> th.Tensor:
        """``mask`` with each known target masked out for this UAV where ``pursuit_capacity`` teammates
        or more are nearer to it, as long as some target is still to be found (neither known nor caught)."""
        m = self.targets.count
        targets = self.targets.take(obs)  # (..., M, 7)
        target_xy, mate_xy = targets[..., :2], self.teammates.take(obs)[..., :2]  # dx, dy from this UAV, over L
        mate_gap = (target_xy.unsqueeze(-3) - mate_xy.unsqueeze(-2)).square().sum(dim=-1)  # (..., N - 1, M)
        nearer = (mate_gap < target_xy.square().sum(dim=-1).unsqueeze(-2)).sum(dim=-2)  # (..., M) teammates nearer
        unfound = (targets[..., self.known_column] < 0.5) & (targets[..., self.caught_column] < 0.5)
        searching = unfound.sum(dim=-1, keepdim=True) > 0  # (..., 1); a sum, as ONNX has no boolean any
        pursued = (nearer < self.pursuit_capacity) | ~searching
        return th.cat([mask[..., :m] & pursued, mask[..., m:]], dim=-1)

    def _nearest_teammates(self, obs: th.Tensor, mask: th.Tensor) -> th.Tensor:
        """``mask`` with every teammate but the ``nearest_teammates`` nearest masked out (the lower index first, on a tie)."""
        m, n = self.targets.count, self.teammates.count
        distance = self.teammates.take(obs)[..., self.teammate_distance_column]  # (..., N - 1), unclipped
        # Rank by pairwise comparison (ONNX exports no stable sort): how many teammates come before each.
        closer, level = distance.unsqueeze(-1) < distance.unsqueeze(-2), distance.unsqueeze(-1) == distance.unsqueeze(-2)
        before = closer | (level & self.teammate_tie_order)  # before[..., l, j]: teammate l comes before teammate j
        rank = before.sum(dim=-2)
        near = mask[..., m : m + n] & (rank < self.nearest_teammates)
        return th.cat([mask[..., :m], near, mask[..., m + n :]], dim=-1)

    def act(self, own: th.Tensor, latent: th.Tensor) -> th.Tensor:
        """MIP: the action from the own embedding h_{-g} and a latent goal (``on_path`` only)."""
        assert self.on_path, "this actor was built with on_path=False: its MIP does not read a latent"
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
    """Per-agent centralised Q_i(o, a) with attention over the other agents and over the targets,
    ``n_critics`` Q heads on one shared trunk or each on its own, the global goal cognition
    p(g | o, a) on the trunk's features (one head, applied to each trunk's; the first trunk's is
    the one the losses see), and the optional decoder of the agent's target tokens from a sample
    of it. With ``on_path`` each Q head reads [e_i, g_i, a_i]; without, [trunk features, a_i]."""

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
        on_path: bool = True,
        sampling: bool = False,
    ) -> None:
        super().__init__()
        self.on_path, self.sampling, self.embed_dim = on_path, sampling, embed_dim
        width = hidden[-1] if hidden else embed_dim
        n_trunks = 1 if share_trunk else n_critics
        self.trunks = nn.ModuleList(
            CriticTrunk(layout, n_agents, action_dim, embed_dim, n_heads, width) for _ in range(n_trunks)
        )
        q_inputs = embed_dim + latent_dim if on_path else 3 * embed_dim
        self.q_heads = nn.ModuleList(mlp(q_inputs + action_dim, hidden, 1) for _ in range(n_critics))
        self.cognition = GaussianHead(3 * embed_dim, latent_dim, width)
        target_size = layout.targets.count * layout.targets.width
        self.decoder = mlp(latent_dim, hidden[-1:], target_size) if decoder else None

    def forward(self, obs: th.Tensor, actions: th.Tensor, extras: bool = True) -> CriticOutput:
        """Q values, and with ``extras`` the global cognition and the first trunk's attention weights (targets skip them)."""
        inputs, cognitions, weights = [], [], None
        for k, trunk in enumerate(self.trunks):
            agents = trunk.encode(obs, actions)  # (B, N, d)
            features, trunk_weights = trunk(obs, agents, agents)
            weights = trunk_weights if k == 0 else weights
            # Without on_path the cognition is a side output, computed only when asked for.
            cognitions.append(self.cognition(features) if self.on_path or (extras and k == 0) else None)
            inputs.append(self._q_input(features, cognitions[-1], actions))
        q_values = [q(inputs[k % len(inputs)]) for k, q in enumerate(self.q_heads)]
        return CriticOutput(q_values, cognitions[0], weights) if extras else CriticOutput(q_values)

    def _q_input(self, features: th.Tensor, cognition: Gaussian | None, actions: th.Tensor) -> th.Tensor:
        """What the Q heads read: [e_i, g_i, a_i] (``on_path``) or [the trunk's features, a_i]."""
        if not self.on_path:
            return th.cat([features, actions], dim=-1)
        assert cognition is not None
        latent = acting_latent(cognition, self.sampling and self.training)
        return th.cat([features[..., : self.embed_dim], latent, actions], dim=-1)

    def q_with_own_action(self, obs: th.Tensor, buffer_actions: th.Tensor, own_actions: th.Tensor) -> th.Tensor:
        """Q_i(o, a_1..mu(o_i)..a_N) for every agent i, ``(B, N, 1)``, first head (the MADDPG gradient, Eq. 31).

        Replacing a_i only changes agent i's own encoding, so agent i queries with its encoding under
        mu(o_i) while attending over the others' encodings under their stored actions: one pass
        instead of N.
        """
        trunk = self.trunks[0]
        stored, own = trunk.encode(obs, buffer_actions), trunk.encode(obs, own_actions)
        features = trunk(obs, own, stored)[0]
        return self.q_heads[0](self._q_input(features, self.cognition(features) if self.on_path else None, own_actions))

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
    :param cognition_on_path: the actor acts on its local cognition and the Q heads read the global
        one (True, the default), or both cognitions are side outputs that only the KL terms see
        (False, as in sb3-roundup 0.1, where they collapse to one constant).
    :param cognition_sampling: on the path, act on a reparameterised sample of each cognition while
        training (True) rather than on its mean (False, the default). The KL terms widen the
        Gaussians, and acting on samples of wide Gaussians drowns the latent in noise: measured on
        the easy setting, 0.20 success against 0.72 on the mean (``docs/algorithms.md``).
    :param nearest_target_only: the actor attends to its nearest known target only, not to every
        known one (off by default; the same with one target). On two-target presets a roundup-4v1
        actor rounds up both targets far more often with it (docs/results.md, "Two targets at once").
    :param length_scale: the actor reads the observation's lengths times this factor, clipped to
        [-1, 1] (1, the default, changes nothing). The observations divide lengths by the arena's
        side, so 1.6 shows the 4 km presets in the 2.5 km presets' units, and an actor trained in
        2.5 km acts in 4 km at the sizes it learnt (docs/results.md, "The arena's scale").
    :param nearest_teammates: the actor attends to this many of its nearest teammates only (``None``,
        the default: to all). 3 shows a roundup-4v1 actor as many teammates on roundup-6v2 / 8v2 as it
        learnt with (docs/results.md, "As many teammates as it learnt with").
    :param pursuit_capacity: while some target is still to be found, the actor attends to a known
        target only if fewer than this many teammates are nearer to it (``None``, the default: no
        limit; the same with one target); a UAV left with no target searches. 4 sends a roundup-4v1
        actor's team after the first target four at a time (docs/results.md, "Four after a target,
        the rest searching").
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
        cognition_on_path: bool = True,
        cognition_sampling: bool = False,
        nearest_target_only: bool = False,
        length_scale: float = 1.0,
        nearest_teammates: int | None = None,
        pursuit_capacity: int | None = None,
        **kwargs: Any,
    ) -> None:
        self.embed_dim, self.n_heads, self.latent_dim = embed_dim, n_heads, latent_dim
        self.net_arch = [128] if net_arch is None else list(net_arch)
        self.cognition_decoder = cognition_decoder
        self.share_critic_trunk = share_critic_trunk
        self.cognition_on_path, self.cognition_sampling = cognition_on_path, cognition_sampling
        self.nearest_target_only, self.length_scale = nearest_target_only, length_scale
        self.nearest_teammates = nearest_teammates
        self.pursuit_capacity = pursuit_capacity
        super().__init__(*args, **kwargs)

    def make_actor(self) -> nn.Module:
        return GCMSAActor(
            self.obs_layout,
            self.action_dim,
            self.embed_dim,
            self.n_heads,
            self.net_arch,
            self.latent_dim,
            self.cognition_on_path,
            self.cognition_sampling,
            self.nearest_target_only,
            self.length_scale,
            self.nearest_teammates,
            self.pursuit_capacity,
        )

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
            self.cognition_on_path,
            self.cognition_sampling,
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
            "cognition_on_path": self.cognition_on_path,
            "cognition_sampling": self.cognition_sampling,
            "nearest_target_only": self.nearest_target_only,
            "length_scale": self.length_scale,
            "nearest_teammates": self.nearest_teammates,
            "pursuit_capacity": self.pursuit_capacity,
        }


MlpPolicy = GCMSAPolicy
