"""Diagonal Gaussian goal cognitions and the analytic KL divergences between them (Eq. 26, 29, 30)."""

from __future__ import annotations

from typing import NamedTuple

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
        """The same distribution with gradients stopped (the stop_grad of Eq. 29 in DESIGN.md)."""
        return Gaussian(self.mean.detach(), self.log_std.detach())


def kl_divergence(p: Gaussian, q: Gaussian) -> th.Tensor:
    """KL(p || q) summed over the latent dimensions, ``(...)``; broadcasts over leading axes."""
    var_ratio = th.exp(2 * (p.log_std - q.log_std))
    mean_term = ((p.mean - q.mean) / q.log_std.exp()) ** 2
    return 0.5 * (var_ratio + mean_term - 1.0 - 2 * (p.log_std - q.log_std)).sum(dim=-1)


def pairwise_kl(cognition: Gaussian) -> th.Tensor:
    """Team cognitive dissonance: for each agent i, the mean over k != i of KL(g_i || g_k).

    :param cognition: per-agent Gaussians ``(B, N, latent_dim)``.
    :return: ``(B, N)``. The paper sums over k (Eq. 26, 30); the mean keeps the weights alpha and
        beta meaning the same whatever the number of agents.
    """
    p = Gaussian(cognition.mean[:, :, None], cognition.log_std[:, :, None])  # agent i on axis 1
    q = Gaussian(cognition.mean[:, None, :], cognition.log_std[:, None, :])  # agent k on axis 2
    kl = kl_divergence(p, q)  # (B, N, N)
    n = kl.shape[-1]
    off_diagonal = 1.0 - th.eye(n, device=kl.device, dtype=kl.dtype)
    return (kl * off_diagonal).sum(dim=-1) / max(n - 1, 1)


class GaussianHead(nn.Module):
    """Maps features to a diagonal Gaussian over the latent goal: q(g | o_i) or p(g | o, a)."""

    def __init__(self, in_dim: int, latent_dim: int, hidden: int) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, 2 * latent_dim))

    def forward(self, features: th.Tensor) -> Gaussian:
        mean, log_std = self.net(features).chunk(2, dim=-1)
        return Gaussian(mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX))
