"""MAPPO's networks: an attention actor on the agent's own observation, and a centralised value of
the agent's arena that attends over its teammates' observations, with its value normalisation.

Actor (decentralised, shared by every agent): GCMSA's OBI encoders (:class:`EntityEncoder`: one
ReLU encoder for the own state and walls, one for the entity tokens of every type) and its MSA
(:class:`SoftAttention`, the own embedding as the query over the target, teammate and obstacle
tokens, masked where a target is unknown) give ``[h_own, x]``; an MLP maps it to the mean of a
diagonal Gaussian with a learned, state-independent log std (SB3's ``DiagGaussianDistribution``).
None of its weights depends on how many teammates, targets or obstacles there are.

Value (centralised, shared by every agent): V_i reads agent i's arena, the observations of all its
agents at that step, the agent-specific global state of MAPPO (Yu et al. 2022). Each
agent's observation is encoded as the actor encodes it (its own encoders: MAPPO keeps actor and
critic apart); agent i's encoding is the query of a soft attention over its teammates' encodings,
and an MLP maps ``[e_i, context_i]`` to V_i. The teammates enter as a set: V_i does not change when
they are relabelled, and the same weights serve any team size.

Value normalisation (:class:`ValueNormalizer`): the value head predicts returns standardised by a
running mean and standard deviation of the returns seen so far (MAPPO's ``ValueNorm``), so the
value loss keeps one scale while the returns grow from the random policy's to the trained one's.
"""

from __future__ import annotations

import math
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.policies.attention import SoftAttention
from sb3_roundup.policies.base import mlp
from sb3_roundup.policies.gcmsa import EntityEncoder


class ObservationEncoder(nn.Module):
    """``[h_own, x]`` ``(..., 2 * embed_dim)`` of observations ``(..., obs_dim)``: GCMSA's OBI and MSA (module docstring)."""

    def __init__(self, layout: ObservationLayout, embed_dim: int, n_heads: int) -> None:
        super().__init__()
        self.entities = EntityEncoder(layout, embed_dim)
        self.attention = SoftAttention(embed_dim, embed_dim, embed_dim, n_heads)
        self.out_dim = 2 * embed_dim

    def forward(self, obs: th.Tensor) -> th.Tensor:
        own, tokens, visible = self.entities(obs)
        context, _ = self.attention(own.unsqueeze(-2), tokens, visible.unsqueeze(-2))
        return th.cat([own, context.squeeze(-2)], dim=-1)


class AttentionActor(nn.Module):
    """The Gaussian's mean action ``(..., act_dim)`` from each agent's own observation ``(..., obs_dim)``."""

    def __init__(self, layout: ObservationLayout, action_dim: int, embed_dim: int, n_heads: int, hidden: list[int]) -> None:
        super().__init__()
        self.encoder = ObservationEncoder(layout, embed_dim, n_heads)
        self.head = mlp(self.encoder.out_dim, hidden, action_dim)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        return self.head(self.encoder(obs))


class CentralisedValue(nn.Module):
    """V_i for every agent of each arena, ``(..., N)``, from the arena's observations ``(..., N, obs_dim)``,
    in the value normaliser's units."""

    def __init__(self, layout: ObservationLayout, embed_dim: int, n_heads: int, hidden: list[int]) -> None:
        super().__init__()
        self.encoder = ObservationEncoder(layout, embed_dim, n_heads)
        self.teammates = SoftAttention(self.encoder.out_dim, self.encoder.out_dim, embed_dim, n_heads)
        self.head = mlp(self.encoder.out_dim + embed_dim, hidden, 1)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        encoded = self.encoder(obs)  # (..., N, 2d): each agent's own view
        n_agents = obs.shape[-2]
        others = ~th.eye(n_agents, dtype=th.bool, device=obs.device)  # agent i attends over k != i
        context, _ = self.teammates(encoded, encoded, others)
        return self.head(th.cat([encoded, context], dim=-1)).squeeze(-1)


class ValueNormalizer(nn.Module):
    """Running mean and variance of the returns, as MAPPO's ``ValueNorm``: exponential moving averages
    of the mean and the mean square with weight ``beta`` per update, debiased as Adam debiases its
    moments (so the first update gives the first batch's statistics exactly). With ``beta`` near 1
    every update counts almost alike: the statistics of all returns seen so far.

    The statistics are buffers, saved with the policy's weights.

    :param beta: the averages' decay per :meth:`update`.
    :param min_variance: a floor on the variance, so near-constant returns do not blow up the scale.
    """

    def __init__(self, beta: float = 0.99999, min_variance: float = 1e-2) -> None:
        super().__init__()
        if not 0 < beta < 1:
            raise ValueError(f"beta={beta!r} is invalid: must be in (0, 1)")
        self.beta, self.min_variance = beta, min_variance
        self.register_buffer("running_mean", th.zeros((), dtype=th.float64))
        self.register_buffer("running_mean_sq", th.zeros((), dtype=th.float64))
        self.register_buffer("debiasing", th.zeros((), dtype=th.float64))

    @th.no_grad()
    def update(self, returns: th.Tensor) -> None:
        """Fold a batch of returns (any shape) into the statistics."""
        returns = returns.detach().to(th.float64)
        for buffer, value in ((self.running_mean, returns.mean()), (self.running_mean_sq, returns.square().mean())):
            buffer.mul_(self.beta).add_(value * (1 - self.beta))
        self.debiasing.mul_(self.beta).add_(1 - self.beta)

    def mean_std(self) -> tuple[th.Tensor, th.Tensor]:
        """The debiased mean and standard deviation (0 and ``sqrt(min_variance)`` before any update)."""
        scale = self.debiasing.clamp_min(1e-5)
        mean, mean_sq = self.running_mean / scale, self.running_mean_sq / scale
        return mean, (mean_sq - mean.square()).clamp_min(self.min_variance).sqrt()

    def normalize(self, values: th.Tensor) -> th.Tensor:
        mean, std = self.mean_std()
        return ((values - mean) / std).to(values.dtype)

    def denormalize(self, values: th.Tensor) -> th.Tensor:
        mean, std = self.mean_std()
        return (values * std + mean).to(values.dtype)


class MAPPOPolicy(BasePolicy):
    """MAPPO's parameter-shared attention actor and centralised attention value (module docstring).

    The actor reads one agent's observation ``(..., obs_dim)``, so ``predict`` on the VecEnv's flat
    slots is decentralised execution. The value reads whole arenas ``(..., N, obs_dim)``.

    :param observation_space: one agent's observation space.
    :param action_space: one agent's action space (a Box in [-1, 1]; SB3 clips the Gaussian's samples to it).
    :param lr_schedule: learning rate schedule.
    :param layout_counts: ``(uavs, targets, obstacles)`` of the observation layout, which
        ``ObservationLayout.build`` rebuilds, and a fourth count, 1, where it has the searched ground;
        set by the algorithm from the env. Plain numbers, so that a saved model holds no pickled layout.
    :param embed_dim: size of the entity embeddings and attention values; a multiple of ``n_heads``.
    :param n_heads: attention heads.
    :param net_arch: hidden layers of the actor's and the value's heads, a list for both or
        ``dict(pi=[...], vf=[...])`` (default [128], as GCMSA's heads).
    :param log_std_init: initial log standard deviation of the Gaussian (state-independent, learned).
    :param ortho_init: orthogonal initialisation, as SB3's PPO does it (gain sqrt(2) for the hidden
        layers, 0.01 for the mean action, 1 for the value).
    :param normalize_value: learn the value in the units of a :class:`ValueNormalizer` of the returns.
    :param use_sde: not supported (accepted because SB3's on-policy setup passes it).
    :param optimizer_class: optimiser of actor, log std and value together.
    :param optimizer_kwargs: extra optimiser arguments.
    """

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        layout_counts: tuple[int, ...] | list[int],
        embed_dim: int = 64,
        n_heads: int = 4,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        log_std_init: float = 0.0,
        ortho_init: bool = True,
        normalize_value: bool = True,
        use_sde: bool = False,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ) -> None:
        if use_sde:
            raise ValueError("use_sde=True is not supported by MAPPO's policy: it explores with a state-independent std")
        super().__init__(observation_space, action_space, optimizer_class=optimizer_class, optimizer_kwargs=optimizer_kwargs)
        self.layout_counts = tuple(int(c) for c in layout_counts)
        if len(self.layout_counts) not in (3, 4) or self.layout_counts[3:] not in ((), (1,)):
            raise ValueError(
                f"layout_counts={layout_counts!r} is invalid: must be (uavs, targets, obstacles), or with a 1 after "
                "them for the searched ground"
            )
        self.obs_layout = ObservationLayout.build(*self.layout_counts[:3], len(self.layout_counts) == 4)
        if self.obs_layout.size != observation_space.shape[0]:
            raise ValueError(
                f"layout_counts={self.layout_counts} give {self.obs_layout.size} values but the observation space has "
                f"shape {observation_space.shape}"
            )
        self.embed_dim, self.n_heads = embed_dim, n_heads
        self.net_arch = [128] if net_arch is None else net_arch
        pi_arch, vf_arch = (
            (self.net_arch["pi"], self.net_arch["vf"]) if isinstance(self.net_arch, dict) else (self.net_arch, self.net_arch)
        )
        self.log_std_init, self.ortho_init, self.normalize_value = log_std_init, ortho_init, normalize_value
        self.action_dim = action_space.shape[0]
        self.action_dist = DiagGaussianDistribution(self.action_dim)
        self.actor = AttentionActor(self.obs_layout, self.action_dim, embed_dim, n_heads, list(pi_arch))
        self.log_std = nn.Parameter(th.full((self.action_dim,), float(log_std_init)))
        self.value = CentralisedValue(self.obs_layout, embed_dim, n_heads, list(vf_arch))
        self.value_norm = ValueNormalizer() if normalize_value else None
        if ortho_init:
            for module, last_gain in ((self.actor, 0.01), (self.value, 1.0)):
                module.apply(lambda m: self.init_weights(m, gain=math.sqrt(2)))
                self.init_weights(module.head[-1], gain=last_gain)
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            lr_schedule=self._dummy_schedule,
            layout_counts=self.layout_counts,
            embed_dim=self.embed_dim,
            n_heads=self.n_heads,
            net_arch=self.net_arch,
            log_std_init=self.log_std_init,
            ortho_init=self.ortho_init,
            normalize_value=self.normalize_value,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data

    # ------------------------------------------------------------------ actor
    def get_distribution(self, obs: th.Tensor) -> DiagGaussianDistribution:
        """The action distribution of observations ``(S, obs_dim)``, one row per agent."""
        return self.action_dist.proba_distribution(self.actor(obs), self.log_std)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        assert isinstance(observation, th.Tensor)
        return self.get_distribution(observation).get_actions(deterministic=deterministic)

    # ------------------------------------------------------------------ value
    def normalized_values(self, obs: th.Tensor) -> th.Tensor:
        """The value head's output ``(..., N)`` for arenas ``(..., N, obs_dim)``, in the normaliser's units."""
        return self.value(obs)

    def predict_values(self, obs: th.Tensor) -> th.Tensor:  # type: ignore[override]
        """V_i in return units ``(..., N)`` for arenas ``(..., N, obs_dim)``."""
        values = self.value(obs)
        return values if self.value_norm is None else self.value_norm.denormalize(values)

    # ------------------------------------------------------------------ both
    def forward(self, obs: th.Tensor, deterministic: bool = False) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """For arenas ``(B, N, obs_dim)``: actions ``(B, N, act_dim)`` (not yet clipped), values in return
        units ``(B, N)`` and the actions' log-probabilities ``(B, N)``."""
        arenas, flat = obs.shape[:-1], obs.flatten(end_dim=-2)
        distribution = self.get_distribution(flat)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        return actions.unflatten(0, arenas), self.predict_values(obs), log_prob.unflatten(0, arenas)

    def evaluate_actions(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """For arenas ``(M, N, obs_dim)`` and their actions ``(M, N, act_dim)``: the values in the
        normaliser's units, the actions' log-probabilities and the entropies, each ``(M, N)``."""
        arenas = obs.shape[:-1]
        distribution = self.get_distribution(obs.flatten(end_dim=-2))
        log_prob = distribution.log_prob(actions.flatten(end_dim=-2)).unflatten(0, arenas)
        entropy = distribution.entropy()
        assert entropy is not None  # (a Gaussian's entropy is analytic)
        return self.normalized_values(obs), log_prob, entropy.unflatten(0, arenas)


MlpPolicy = MAPPOPolicy
