"""The multi-head soft attention: masking, and the single-token path against the general one."""

import torch as th

from sb3_roundup.policies.attention import SoftAttention


def _attention(seed=0):
    th.manual_seed(seed)
    return SoftAttention(8, 6, 8, 2)


def test_masked_tokens_get_no_weight_and_a_blind_query_no_context():
    attention = _attention()
    query, tokens = th.randn(5, 1, 8), th.randn(5, 3, 6)
    mask = th.tensor([[1, 0, 1], [0, 0, 0], [1, 1, 1], [0, 1, 0], [1, 0, 0]], dtype=th.bool).unsqueeze(1)
    context, weights = attention(query, tokens, mask)
    assert context.shape == (5, 1, 8) and weights.shape == (5, 1, 2, 3)
    assert (weights[~mask.expand(5, 1, 3).unsqueeze(2).expand(5, 1, 2, 3)] == 0).all()
    assert th.allclose(weights[[0, 2, 3, 4]].sum(-1), th.ones(4, 1, 2))
    assert (context[1] == 0).all()  # sees nothing: zero context, not NaN


def test_a_single_token_takes_the_short_path_with_the_same_result_and_gradients():
    """One visible token has weight exactly 1 (the general path with a masked second token gives
    exactly that), an unseen one 0: the short path must agree, gradients included, to the last bit
    or two (its value product runs on one token per query, the general one on two)."""
    query, token = th.randn(7, 1, 8, requires_grad=True), th.randn(7, 1, 6)
    visible = (th.arange(7) % 3 != 0).reshape(7, 1, 1)
    padded_tokens = th.cat([token, th.randn(7, 1, 6)], dim=-2)
    padded_mask = th.cat([visible, th.zeros_like(visible)], dim=-1)
    results = []
    for tokens, mask in ((token, visible), (padded_tokens, padded_mask)):
        attention = _attention()
        context, weights = attention(query, tokens, mask)
        context.square().sum().backward()
        query_grad = th.zeros_like(query) if query.grad is None else query.grad.clone()  # no scores, no gradient
        results.append((context, weights[..., :1], attention.key_value.weight.grad[8:].clone(), query_grad))
        query.grad = None
    for short, general in zip(*results, strict=True):
        assert th.allclose(short, general, rtol=1e-6, atol=1e-6)
