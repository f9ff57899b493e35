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


@pytest.mark.parametrize("sampling", [False, True])
def test_training_acts_on_the_mean_or_with_cognition_sampling_on_a_sample(batch, sampling):
    env, obs, _ = batch
    actor = GCMSA("MlpPolicy", env, seed=0, policy_kwargs=dict(cognition_sampling=sampling)).actor
    with th.no_grad():
        actor.train(True)
        first, second = actor(obs, extras=False).actions, actor(obs, extras=False).actions
        actor.train(False)
        third, fourth = actor(obs, extras=False).actions, actor(obs, extras=False).actions
    assert th.equal(first, second) != sampling  # a fresh sample each call only when sampling
    assert th.equal(third, fourth) and th.equal(third, first) != sampling  # acting is always on the mean


def test_changing_the_global_latent_changes_q(batch):
    env, obs, actions = batch
    critic = GCMSA("MlpPolicy", env, seed=0).critic.train(False)
    with th.no_grad():
        output = critic(obs, actions)
        features, _ = critic.trunks[0](obs, *(2 * [critic.trunks[0].encode(obs, actions)]))
        q_input = critic._q_input(features, output.cognition, actions)  # [e_i, g_i, a_i]
        assert th.allclose(critic.q_heads[0](q_input), output.q_values[0], atol=1e-6)
        q_input[..., critic.embed_dim : critic.embed_dim + output.cognition.mean.shape[-1]] += 1.0
        moved = critic.q_heads[0](q_input)
    assert (moved - output.q_values[0]).abs().mean() > 1e-3


@pytest.mark.parametrize("on_path", [True, False])
def test_td_and_policy_gradient_reach_the_cognitions_only_on_path(on_path):
    """With the consistency weights at zero, only the TD and policy-gradient losses train; on the
    path they train both cognition heads, off it (sb3-roundup 0.1) neither."""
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
        policy_kwargs=dict(cognition_on_path=on_path),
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
    assert reached_critic == on_path and reached_actor == on_path


def test_a_checkpoint_from_before_the_option_loads_off_path(tmp_path):
    """A 0.1 checkpoint has no ``cognition_on_path`` in its policy_kwargs: it loads as it was trained."""
    env = make_vec_env("roundup-3v1", n_envs=2, seed=0)
    model = GCMSA("MlpPolicy", env, seed=0, policy_kwargs=dict(cognition_on_path=False))
    del model.policy_kwargs["cognition_on_path"]  # what 0.1 saved
    model.save(tmp_path / "old")
    assert not GCMSA.load(tmp_path / "old").actor.on_path
    model = GCMSA("MlpPolicy", env, seed=0)
    assert model.policy_kwargs["cognition_on_path"] is True  # saved explicitly from now on
    model.save(tmp_path / "new")
    assert GCMSA.load(tmp_path / "new").actor.on_path
