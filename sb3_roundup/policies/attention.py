"""Multi-head soft attention (MSA, Eq. 20-21 and 23 of the paper) over a masked set of entity tokens."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import torch as th
import torch.nn.functional as F
from torch import nn

#: From this many tokens on, one query over its own tokens takes ``SoftAttention._one_query`` inside
#: :func:`folding`. It does fewer multiply-adds at any count, but part of them as batched products
#: of tiny matrices, which torch runs slowly on CPU; where it starts to pay is measured by
#: ``benchmarks/fold_threshold.py`` (BENCHMARKS.md).
FOLD_FROM_TOKENS = 4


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
        self.fold = False  # one query over its own tokens takes _one_query (set by folding())

    def forward(
        self, query: th.Tensor, tokens: th.Tensor, mask: th.Tensor | None = None, bias: th.Tensor | None = None
    ) -> tuple[th.Tensor, th.Tensor]:
        """Attend from each of Q queries ``(..., Q, query_dim)`` over the same T tokens ``(..., T, token_dim)``.

        Sets are small (a handful of entities), so the scores are broadcast products rather than
        batched matrix products, which torch runs slowly on many tiny matrices. Two shortcuts give
        the same result to rounding: one token (``_single_token``), and inside :func:`folding`, one
        query over its own ``FOLD_FROM_TOKENS`` tokens or more (``_one_query``).

        :param mask: ``(..., Q, T)`` (or broadcastable), true where a token may be attended; a query
            that sees no token gets a zero context (and zero weights) rather than NaN.
        :param bias: instead of ``mask``, an additive ``(Q, T)`` score bias (0 or -1e9) for a fixed
            pattern in which every query sees at least one token (cheaper).
        :return: ``(context (..., Q, embed_dim), weights (..., Q, K, T))``.
        """
        k_heads, d = self.n_heads, self.embed_dim
        if mask is not None and not th.jit.is_tracing():  # (an export traces the general path)
            if tokens.shape[-2] == 1:
                return self._single_token(query, tokens, mask)
            own_tokens = query.shape[-2] == 1 and query.shape[:-2] == tokens.shape[:-2]  # one query over its own
            if self.fold and own_tokens and tokens.shape[-2] >= FOLD_FROM_TOKENS:
                return self._one_query(query, tokens, mask)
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

    def _one_query(self, query: th.Tensor, tokens: th.Tensor, mask: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """One query over its own T tokens (each UAV over the entities it sees): the general path's
        context and weights (to rounding), with W_k and W_v moved from the T tokens to the one query.

        <W_q^k q, W_k^k h_j> = <(W_k^k)^T W_q^k q, h_j>, and sum_j alpha_j^k W_v^k h_j =
        W_v^k (sum_j alpha_j^k h_j): per query, one product with each of W_k and W_v instead of T,
        and no (T, K, d) keys and values. The scores and the weighted sums of the tokens are batched
        matrix products over the queries, with the weights laid out (K, T) as they are returned.
        """
        k_heads, d = self.n_heads, self.embed_dim
        leading, (n_tokens, token_dim) = tokens.shape[:-2], tokens.shape[-2:]
        flat_tokens = tokens.reshape(-1, n_tokens, token_dim)  # (P, T, E)
        w_q = self.query.weight.view(k_heads, d, -1)
        w_k, w_v = self.key_value.weight.view(2, k_heads, d, token_dim).unbind(0)  # (K, d, E) each
        q = th.matmul(query.reshape(1, -1, query.shape[-1]), w_q.transpose(1, 2))  # (K, P, d): heads first
        folded = th.bmm(q, w_k).transpose(0, 1)  # (P, K, E): (W_k^k)^T W_q^k q
        logits = th.bmm(folded, flat_tokens.transpose(1, 2)) * (1.0 / math.sqrt(d))  # (P, K, T)
        visible = mask.expand(*leading, 1, n_tokens).reshape(-1, 1, n_tokens).to(logits.dtype)  # (P, 1, T)
        weights = th.softmax(logits.masked_fill(visible == 0, -1e9), dim=-1) * visible
        weights = weights / weights.sum(dim=-1, keepdim=True).clamp_min(1e-8)
        pooled = th.bmm(weights, flat_tokens)  # (P, K, E): sum_j alpha_j^k h_j
        context = th.bmm(pooled.transpose(0, 1), w_v.transpose(1, 2)).transpose(0, 1)  # (P, K, d)
        return th.relu(context.reshape(*leading, 1, k_heads * d)), weights.view(*leading, 1, k_heads, n_tokens)

    def _keys(self, tokens: th.Tensor) -> th.Tensor:
        """W_k h, from the first half of ``key_value``'s weight."""
        return F.linear(tokens, self.key_value.weight[: self.n_heads * self.embed_dim])

    def _values(self, tokens: th.Tensor) -> th.Tensor:
        """W_v h, from the second half. Two products rather than one split: keys and values come out
        contiguous, so the broadcast products over them run faster (0.5 ms of GCMSA's update), and
        the single-token path computes no keys at all."""
        return F.linear(tokens, self.key_value.weight[self.n_heads * self.embed_dim :])


@contextmanager
def folding(attentions: Sequence[SoftAttention]) -> Iterator[None]:
    """Inside, ``attentions`` fold one query over its own tokens (``SoftAttention._one_query``), as
    a model's updates do. Outside, acting and evaluating take the general path, the one the ONNX
    export traces: what a model plays does not depend on this speed-up (it moves the actions in
    their last bits, and over a long episode a few outcomes with them), and a shipped model's card
    replays bit for bit."""
    for attention in attentions:
        attention.fold = True
    try:
        yield
    finally:
        for attention in attentions:
            attention.fold = False


@th.no_grad()
def attention_entropy(weights: th.Tensor) -> th.Tensor:
    """Mean entropy (nats) of attention weights ``(..., T)``; rows that see nothing count as 0.

    A diagnostic for the logs only, so it is kept out of the autograd graph.
    """
    return -(weights * th.log(weights.clamp_min(1e-12))).sum(dim=-1).mean()
