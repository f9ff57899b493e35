"""Diagonal Gaussian goal cognitions and the analytic KL divergences between them (Eq. 26, 29, 30)."""

from __future__ import annotations

from typing import Any, NamedTuple

import torch as th
from torch import nn

#: log-std bounds keep the KL terms finite early in training.
LOG_STD_MIN, LOG_STD_MAX = -2.0, 1.0


class Gaussian(NamedTuple):
    """A diagonal Gaussian over the latent goal g: mean and log standard deviation, ``(..., latent_dim)``."""

    mean: th.Tensor
    log_std: th.Tensor

    def rsample(self) -> th.Tensor:
        """A reparameterised sample (gradients flow to mean and log_std)."""
        return self.mean + self.log_std.exp() * th.randn_like(self.mean)

    def detach(self) -> Gaussian:
        """The same distribution with gradients stopped (the stop_grad of Eq. 29; docs/algorithms.md)."""
        return Gaussian(self.mean.detach(), self.log_std.detach())


def kl_divergence(p: Gaussian, q: Gaussian) -> th.Tensor:
    """KL(p || q) summed over the latent dimensions, ``(...)``; broadcasts over leading axes."""
    log_ratio = p.log_std - q.log_std
    mean_term = ((p.mean - q.mean) / q.log_std.exp()).square()
    return 0.5 * (th.exp(2 * log_ratio) + mean_term - 1.0 - 2 * log_ratio).sum(dim=-1)


def pairwise_kl(cognition: Gaussian) -> th.Tensor:
    """Team cognitive dissonance: for each agent i, the mean over k != i of KL(g_i || g_k).

    :param cognition: per-agent Gaussians ``(B, N, latent_dim)``.
    :return: ``(B, N)``. The paper sums over k (Eq. 26, 30); the mean keeps the weights alpha and
        beta meaning the same whatever the number of agents.
    """
    return _PairwiseKL.apply(cognition.mean, cognition.log_std)


class _PairwiseKL(th.autograd.Function):
    """:func:`pairwise_kl` as :func:`kl_divergence` computes it, with its gradient written out.

    With u_ik = l_i - l_k and z_ik = (m_i - m_k) / s_k (s = exp(l)), KL(g_i || g_k) is
    0.5 * sum_d (exp(2 u) + z^2 - 1 - 2 u), so d/dm_i = z / s_k = -d/dm_k, d/dl_i = exp(2 u) - 1
    and d/dl_k = -(exp(2 u) - 1) - z^2. The team terms run at every update on (B, N, N, latent)
    tensors, where autograd's two dozen small backward ops cost more than the arithmetic
    (``tests/test_losses.py`` checks this gradient against autograd's). KL(g_i || g_i) is exactly 0,
    and so is its gradient, so the diagonal needs no mask.
    """

    @staticmethod
    def forward(ctx: Any, mean: th.Tensor, log_std: th.Tensor) -> th.Tensor:
        log_ratio = log_std[:, :, None] - log_std[:, None, :]  # (B, N, N, D): agent i on axis 1, k on axis 2
        std = log_std.exp()[:, None, :]
        ratio = th.exp(2 * log_ratio)
        scaled = (mean[:, :, None] - mean[:, None, :]) / std
        kl = 0.5 * (ratio + scaled.square() - 1.0 - 2 * log_ratio).sum(dim=-1)
        ctx.save_for_backward(ratio, scaled, std)
        return kl.sum(dim=-1) / max(mean.shape[1] - 1, 1)

    @staticmethod
    def backward(ctx: Any, grad: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        ratio, scaled, std = ctx.saved_tensors
        per_pair = (grad / max(ratio.shape[1] - 1, 1))[:, :, None, None]
        d_mean = per_pair * scaled / std  # d/dm_i; d/dm_k is its negative
        d_log_std = per_pair * (ratio - 1.0)  # d/dl_i; d/dl_k adds -z^2
        d_log_std_k = d_log_std + per_pair * scaled.square()
        return d_mean.sum(dim=2) - d_mean.sum(dim=1), d_log_std.sum(dim=2) - d_log_std_k.sum(dim=1)


class GaussianHead(nn.Module):
    """Maps features to a diagonal Gaussian over the latent goal: q(g | o_i) or p(g | o, a)."""

    def __init__(self, in_dim: int, latent_dim: int, hidden: int) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, 2 * latent_dim))

    def forward(self, features: th.Tensor) -> Gaussian:
        mean, log_std = self.net(features).chunk(2, dim=-1)
        return Gaussian(mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX))
