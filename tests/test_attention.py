"""The multi-head soft attention: masking, and its short paths (one token, one query) against the general one."""

from unittest import mock

import torch as th

from sb3_roundup.policies.attention import FOLD_FROM_TOKENS, SoftAttention, folding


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
    """One visible token has weight exactly 1 (two tokens, the second masked, give exactly that), an
    unseen one 0: the short path must agree, gradients included, to the last bit or two (its value
    product runs on one token per query, the two-token one on two)."""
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


def test_one_query_over_its_own_tokens_takes_the_folded_path_with_the_general_result_and_gradients():
    """Inside ``folding`` (a model's updates), a query over its own tokens (each UAV over what it sees,
    enough of them) moves W_k and W_v onto the query (``SoftAttention._one_query``); outside, or with
    two queries over the same tokens, the general path runs. Each query alone must get what it gets
    there: context, weights and every gradient, to rounding."""
    th.manual_seed(1)
    n_tokens = FOLD_FROM_TOKENS + 1
    queries, tokens = th.randn(5, 2, 8, requires_grad=True), th.randn(5, n_tokens, 6, requires_grad=True)
    mask = th.rand(5, 2, n_tokens) > 0.4
    mask[0, 0] = False  # a query that sees nothing
    results = []
    for one_query in (False, True):
        attention = _attention()
        with mock.patch.object(SoftAttention, "_one_query", autospec=True, side_effect=SoftAttention._one_query) as spy:
            attention(queries[:, :1], tokens, mask[:, :1])  # outside folding(): the general path
            with folding([attention]):
                if one_query:
                    outputs = [attention(queries[:, q : q + 1], tokens, mask[:, q : q + 1]) for q in range(2)]
                    context, weights = (th.cat(parts, dim=1) for parts in zip(*outputs, strict=True))
                else:
                    context, weights = attention(queries, tokens, mask)
            assert not attention.fold
        assert spy.call_count == (2 if one_query else 0)
        context.square().sum().backward()
        grads = [tensor.grad.clone() for tensor in (queries, tokens, attention.query.weight, attention.key_value.weight)]
        results.append((context, weights, *grads))
        queries.grad = tokens.grad = None
    for folded, general in zip(results[1], results[0], strict=True):
        assert th.allclose(folded, general, rtol=1e-5, atol=1e-6)
    assert (results[1][0][0, 0] == 0).all() and (results[1][1][0, 0] == 0).all()
