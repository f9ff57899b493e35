"""Multi-head soft attention (MSA, Eq. 20-21 and 23 of the paper) over a masked set of entity tokens."""

from __future__ import annotations

import math

import torch as th
import torch.nn.functional as F
from torch import nn


class SoftAttention(nn.Module):
    """K-head soft attention: queries attend over a set of T tokens, masked where nothing is seen.

    Eq. 20: alpha_j^k = softmax_j(<W_q^k q, W_k^k h_j> / sqrt(d)); Eq. 21: the heads' value sums
    pass through a ReLU, h' = relu(sum_j alpha_j^k W_v^k h_j). Each head has ``embed_dim / K``
    dimensions and the heads are concatenated (as in standard multi-head attention) rather than
    averaged at full width as Eq. 21 writes: K heads then cost what one head costs.

    :param query_dim: size of the query vector (the agent's own embedding).
    :param token_dim: size of each token embedding.
    :param embed_dim: size of the output; a multiple of ``n_heads``.
    :param n_heads: K, the number of heads.
    """

    def __init__(self, query_dim: int, token_dim: int, embed_dim: int, n_heads: int) -> None:
        super().__init__()
        if n_heads < 1 or embed_dim % n_heads:
            raise ValueError(f"n_heads={n_heads} is invalid: must be >= 1 and divide embed_dim={embed_dim}")
        self.n_heads, self.embed_dim = n_heads, embed_dim // n_heads  # embed_dim: one head's size
        self.query = nn.Linear(query_dim, embed_dim, bias=False)
        self.key_value = nn.Linear(token_dim, 2 * embed_dim, bias=False)  # W_k and W_v, one parameter

    def forward(
        self, query: th.Tensor, tokens: th.Tensor, mask: th.Tensor | None = None, bias: th.Tensor | None = None
    ) -> tuple[th.Tensor, th.Tensor]:
        """Attend from each of Q queries ``(..., Q, query_dim)`` over the same T tokens ``(..., T, token_dim)``.

        Sets are small (a handful of entities), so the scores are broadcast products rather than
        batched matrix products, which torch runs slowly on many tiny matrices.

        :param mask: ``(..., Q, T)`` (or broadcastable), true where a token may be attended; a query
            that sees no token gets a zero context (and zero weights) rather than NaN.
        :param bias: instead of ``mask``, an additive ``(Q, T)`` score bias (0 or -1e9) for a fixed
            pattern in which every query sees at least one token (cheaper).
        :return: ``(context (..., Q, embed_dim), weights (..., Q, K, T))``.
        """
        k_heads, d = self.n_heads, self.embed_dim
        if mask is not None and not th.jit.is_tracing() and tokens.shape[-2] == 1:  # (an export traces the general path)
            return self._single_token(query, tokens, mask)
        q = self.query(query).unflatten(-1, (k_heads, d)).unsqueeze(-3)  # (..., Q, 1, K, d)
        k = self._keys(tokens).unflatten(-1, (k_heads, d)).unsqueeze(-4)  # (..., 1, T, K, d)
        v = self._values(tokens).unflatten(-1, (k_heads, d)).unsqueeze(-4)
        logits = (q * k).sum(dim=-1) * (1.0 / math.sqrt(d))  # (..., Q, T, K)
        if mask is None:
            weights = th.softmax(logits if bias is None else logits + bias.unsqueeze(-1), dim=-2)
        else:
            visible = mask.unsqueeze(-1).to(logits.dtype)  # (..., Q, T, 1)
            weights = th.softmax(logits.masked_fill(visible == 0, -1e9), dim=-2) * visible
            weights = weights / weights.sum(dim=-2, keepdim=True).clamp_min(1e-8)
        context = (weights.unsqueeze(-1) * v).sum(dim=-3).flatten(start_dim=-2)  # sum over T, heads side by side
        return th.relu(context), weights.transpose(-1, -2)

    def _single_token(self, query: th.Tensor, tokens: th.Tensor, mask: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """One token (one target): its weight is exactly 1 where it is visible and 0 where not, so the
        scores need not be computed; the context and weights are the general path's (to rounding)."""
        visible = mask.to(tokens.dtype)  # (..., Q, 1)
        value = self._values(tokens)  # (..., 1, E): W_v h
        leading = th.broadcast_shapes(query.shape[:-1], visible.shape[:-1])  # (..., Q)
        context = th.relu(visible * value).expand(*leading, value.shape[-1])  # (..., Q, E)
        weights = visible.unsqueeze(-2).expand(*leading, self.n_heads, 1)  # (..., Q, K, 1)
        return context, weights

    def _keys(self, tokens: th.Tensor) -> th.Tensor:
        """W_k h, from the first half of ``key_value``'s weight."""
        return F.linear(tokens, self.key_value.weight[: self.n_heads * self.embed_dim])

    def _values(self, tokens: th.Tensor) -> th.Tensor:
        """W_v h, from the second half. Two products rather than one split: keys and values come out
        contiguous, so the broadcast products over them run faster (0.5 ms of GCMSA's update), and
        the single-token path computes no keys at all."""
        return F.linear(tokens, self.key_value.weight[self.n_heads * self.embed_dim :])


@th.no_grad()
def attention_entropy(weights: th.Tensor) -> th.Tensor:
    """Mean entropy (nats) of attention weights ``(..., T)``; rows that see nothing count as 0.

    A diagnostic for the logs only, so it is kept out of the autograd graph.
    """
    return -(weights * th.log(weights.clamp_min(1e-12))).sum(dim=-1).mean()
