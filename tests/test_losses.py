"""The cognition KL terms and where each loss's gradients go."""

from collections import defaultdict

import numpy as np
import pytest
import torch as th

from sb3_roundup import GCMSA, MADDPG, make_vec_env
from sb3_roundup.policies.distributions import Gaussian, kl_divergence, pairwise_kl


def test_kl_zero_for_equal_and_positive_otherwise():
    g = Gaussian(th.randn(5, 4), th.randn(5, 4).clamp(-1, 1))
    assert th.allclose(kl_divergence(g, g), th.zeros(5), atol=1e-6)
    other = Gaussian(g.mean + 0.3, g.log_std)
    wider = Gaussian(g.mean, g.log_std + 0.5)
    assert (kl_divergence(g, other) > 0).all() and (kl_divergence(g, wider) > 0).all()
    # The analytic value for one dimension: KL(N(0,1) || N(1,1)) = 1/2.
    unit = Gaussian(th.zeros(1, 1), th.zeros(1, 1))
    shifted = Gaussian(th.ones(1, 1), th.zeros(1, 1))
    assert kl_divergence(unit, shifted).item() == pytest.approx(0.5)


def test_pairwise_kl_is_zero_only_for_a_consistent_team():
    same = Gaussian(th.zeros(2, 3, 4), th.zeros(2, 3, 4))
    assert th.allclose(pairwise_kl(same), th.zeros(2, 3))
    mean = th.zeros(2, 3, 4)
    mean[:, 0] = 1.0  # agent 0 disagrees with the others
    tcd = pairwise_kl(Gaussian(mean, th.zeros(2, 3, 4)))
    assert (tcd > 0).all()
    assert th.allclose(tcd[:, 0], th.full((2,), 2.0))  # mean over k != 0 of KL = 4 * 1/2


def test_pairwise_kl_has_autograds_value_and_gradient():
    """pairwise_kl writes its gradient out by hand: against kl_divergence over every pair (k != i)
    under autograd, and against finite differences (gradcheck, in double precision)."""
    gen = th.Generator().manual_seed(0)
    mean = th.randn(5, 4, 3, dtype=th.float64, generator=gen, requires_grad=True)
    log_std = (th.rand(5, 4, 3, dtype=th.float64, generator=gen) * 3 - 2).requires_grad_()
    weights = th.randn(5, 4, dtype=th.float64, generator=gen)
    i, k = zip(*[(i, k) for i in range(4) for k in range(4) if k != i], strict=True)
    pairs = kl_divergence(Gaussian(mean[:, list(i)], log_std[:, list(i)]), Gaussian(mean[:, list(k)], log_std[:, list(k)]))
    expected = pairs.reshape(5, 4, 3).mean(dim=-1)
    by_autograd = th.autograd.grad((expected * weights).sum(), (mean, log_std))
    tcd = pairwise_kl(Gaussian(mean, log_std))
    assert th.allclose(tcd, expected)
    by_hand = th.autograd.grad((tcd * weights).sum(), (mean, log_std))
    for hand, auto in zip(by_hand, by_autograd, strict=True):
        assert th.allclose(hand, auto)
    assert th.autograd.gradcheck(lambda m, s: pairwise_kl(Gaussian(m, s)), (mean[:2], log_std[:2]))


@pytest.fixture(scope="module")
def model():
    model = GCMSA(
        "MlpPolicy", make_vec_env("roundup-3v1", n_envs=2, seed=0, max_steps=20), seed=0, learning_starts=50, batch_size=16
    )
    model.learn(120)
    return model


def _grads(module):
    return [p.grad for p in module.parameters()]


def _zero_all(model):
    model.actor.zero_grad(set_to_none=True)
    model.critic.zero_grad(set_to_none=True)
    model.actor_target.zero_grad(set_to_none=True)
    model.critic_target.zero_grad(set_to_none=True)


def test_critic_loss_leaves_the_actor_untouched(model):
    data = model.replay_buffer.sample(16)
    _zero_all(model)
    loss, _ = model._critic_loss(data, defaultdict(list))
    loss.backward()
    assert all(g is None for g in _grads(model.actor)) and all(g is None for g in _grads(model.actor_target))
    assert all(g is None for g in _grads(model.critic_target))
    assert any(g is not None and g.abs().sum() > 0 for g in _grads(model.critic))


def test_actor_cognition_losses_do_not_move_the_global_cognition(model):
    data = model.replay_buffer.sample(16)
    _, critic_output = model._critic_loss(data, defaultdict(list))
    _zero_all(model)
    own = model.actor(data.observations)
    scd = model._extra_actor_loss(data, own, critic_output, defaultdict(list))
    scd.backward()
    assert all(p.grad is None for p in model.critic.parameters())  # stop_grad on p(g | o, a)
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.actor.cognition.parameters())
    assert all(p.grad is None for p in model.actor.mip.parameters())  # the action head is not a cognition


def test_policy_gradient_reaches_the_actor_through_the_critic(model):
    data = model.replay_buffer.sample(16)
    _, critic_output = model._critic_loss(data, defaultdict(list))
    _zero_all(model)
    saved = model.beta, model.lambda_scd
    model.beta = model.lambda_scd = 0.0  # the policy gradient alone
    try:
        model._actor_loss(data, critic_output, defaultdict(list)).backward()
    finally:
        model.beta, model.lambda_scd = saved
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.actor.mip.parameters())
    assert all(p.grad is None for p in model.actor_target.parameters())


def test_diagnostics_are_computed_once_per_row_of_the_logs(model):
    """The attention entropies and the latent spread (no loss needs them) are computed only while
    the logger's current row has no value for them; the loss terms are logged at every update."""
    data = model.replay_buffer.sample(16)
    diagnostics = ("critic_attention_entropy", "latent_spread", "attention_entropy")
    for key in diagnostics:
        model.logger.name_to_value.pop(f"train/{key}", None)
    first = defaultdict(list)
    model._actor_loss(data, model._critic_loss(data, first)[1], first)
    assert set(diagnostics) <= set(first) and all(len(first[key]) == 1 for key in diagnostics)
    for key in diagnostics:
        model.logger.record(f"train/{key}", first[key][0])
    second = defaultdict(list)
    model._actor_loss(data, model._critic_loss(data, second)[1], second)
    assert not set(diagnostics) & set(second)
    assert {"td_loss", "tcd_loss", "pg_loss", "scd_loss", "local_tcd_loss"} <= set(second)


@pytest.mark.parametrize("algo", [GCMSA, MADDPG])
def test_n_step_targets_bootstrap_with_the_buffers_discounts(algo, tmp_path):
    env = make_vec_env("roundup-3v1", n_envs=2, seed=0, max_steps=20)
    model = algo("MlpPolicy", env, seed=0, learning_starts=50, batch_size=16, gamma=0.9, n_steps=3)
    assert (model.replay_buffer.n_steps, model.replay_buffer.gamma) == (3, 0.9)
    model.learn(120)
    data = model.replay_buffer.sample(16)
    assert data.discounts is not None  # gamma ** k for the k steps summed
    assert np.isclose(data.discounts.numpy()[..., None], [0.9, 0.81, 0.729]).any(axis=-1).all()

    def target(discounts):
        th.manual_seed(0)  # the same target-policy noise each time
        return model._td_target(data._replace(discounts=discounts))

    bootstrap = target(data.discounts) - data.rewards  # (1 - done) * gamma^k * min Q'
    assert th.allclose(target(2 * data.discounts) - data.rewards, 2 * bootstrap, atol=1e-5)
    assert th.equal(target(th.zeros_like(data.discounts)), data.rewards)

    # Saved and loaded with it; a load may change it, and a loaded buffer then sums the new count.
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    assert algo.load(tmp_path / "model.zip", env=env).replay_buffer.n_steps == 3
    one_step = algo.load(tmp_path / "model.zip", env=env, n_steps=1)
    one_step.load_replay_buffer(tmp_path / "buffer.pkl")
    assert one_step.replay_buffer.n_steps == 1 and one_step.replay_buffer.sample(4).discounts is None
    with pytest.raises(ValueError, match=r"n_steps=0 is invalid: must be an integer >= 1"):
        algo("MlpPolicy", env, n_steps=0)
