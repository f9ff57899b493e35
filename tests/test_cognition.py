"""The goal cognition is on GCMSA's decision path: the action reads the local cognition q(g | o_i),
Q_i reads the global one p(g | o, a), and so the TD and policy-gradient losses reach both."""

from collections import defaultdict

import pytest
import torch as th
from test_critics import joint_batch

from sb3_roundup import GCMSA, make_vec_env


@pytest.fixture(scope="module")
def batch():
    env, obs, actions = joint_batch("roundup-3v1", arenas=8)
    return env, obs, actions


def test_changing_the_latent_changes_the_action(batch):
    env, obs, _ = batch
    actor = GCMSA("MlpPolicy", env, seed=0).actor.train(False)
    with th.no_grad():
        own, _, _ = actor.encoder(obs)
        cognition = actor(obs).cognition
        acting = actor(obs, extras=False).actions
        # Acting deterministically is the MIP on the cognition's mean...
        assert th.allclose(acting, actor.act(own, cognition.mean), atol=1e-6)
        # ...and another latent, same observation, gives another action.
        moved = actor.act(own, cognition.mean + th.randn(cognition.mean.shape, generator=th.Generator().manual_seed(0)))
    assert (moved - acting).abs().mean() > 1e-2


def test_changing_the_global_latent_changes_q(batch):
    env, obs, actions = batch
    critic = GCMSA("MlpPolicy", env, seed=0).critic.train(False)
    with th.no_grad():
        output = critic(obs, actions)
        features, _ = critic.trunk(obs, *(2 * [critic.trunk.encode(obs, actions)]))
        q_input = critic._q_input(features, output.cognition.mean, actions)  # [e_i, g_i, a_i]
        assert th.allclose(critic.q_heads[0](q_input), output.q_values[0], atol=1e-6)
        q_input[..., critic.embed_dim : critic.embed_dim + output.cognition.mean.shape[-1]] += 1.0
        moved = critic.q_heads[0](q_input)
    assert (moved - output.q_values[0]).abs().mean() > 1e-3


def test_td_and_policy_gradient_reach_the_cognitions():
    """With the consistency weights at zero, only the TD and policy-gradient losses train, and on the
    decision path they train both cognition heads."""
    env = make_vec_env("roundup-3v1", n_envs=2, seed=0, max_steps=20)
    model = GCMSA(
        "MlpPolicy",
        env,
        alpha=0.0,
        lambda_scd=0.0,
        beta=0.0,
        seed=0,
        learning_starts=50,
        batch_size=16,
    )
    model.learn(60)
    model.policy.set_training_mode(True)
    data = model.replay_buffer.sample(16)
    model.critic.zero_grad(set_to_none=True)
    critic_loss, critic_output = model._critic_loss(data, defaultdict(list))
    critic_loss.backward()
    reached_critic = any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.critic.cognition.parameters())
    model.actor.zero_grad(set_to_none=True)
    model.critic.requires_grad_(False)
    model._actor_loss(data, critic_output, defaultdict(list)).backward()
    model.critic.requires_grad_(True)
    reached_actor = any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.actor.cognition.parameters())
    assert reached_critic and reached_actor


def test_a_checkpoint_with_the_cognition_off_the_path_is_refused_with_the_reason(tmp_path):
    """sb3-roundup 0.1 trained with the cognition off the decision path; this release no longer builds that actor."""
    model = GCMSA("MlpPolicy", make_vec_env("roundup-3v1", n_envs=2, seed=0), seed=0)
    model.policy_kwargs = {**model.policy_kwargs, "cognition_on_path": False}
    model.save(tmp_path / "old")
    with pytest.raises(ValueError, match="cognition_on_path=False, which this release no longer has: the cognition is always"):
        GCMSA.load(tmp_path / "old")
