"""One gradient update of ``train()`` against a reference written the plain way, on a fixed batch
and fixed parameters: the losses, the gradients and every updated parameter (networks and
targets) agree to floating-point tolerance.

The reference below is the update as ``CentralisedOffPolicyAlgorithm.train`` computed it before
its work was cut (issue 32): each loss term written out, Q_i under the actor's action from two
full encodings of (o_k, a_k), one ``.item()`` per logged value. It uses the networks' own forward
passes and submodules, so it pins the order of computation of the update, not of the networks.
A change made for speed must pass it unchanged; a change meant to alter the mathematics changes
the reference too, and says why.
"""

import functools

import pytest
import torch as th
import torch.nn.functional as F
from stable_baselines3.common.logger import configure
from test_fixed_batch import fixed_batch

from sb3_roundup import GCMSA, MADDPG, make_vec_env
from sb3_roundup.algorithms.base import polyak_update
from sb3_roundup.algorithms.joint_buffer import JointReplayBufferSamples
from sb3_roundup.policies.attention import folding
from sb3_roundup.policies.distributions import kl_divergence, pairwise_kl
from sb3_roundup.policies.maddpg import AgentCentredCritic

RTOL, ATOL = 1e-5, 1e-6
ARENAS = 16

CASES = {
    "gcmsa": (GCMSA, {}),
    "gcmsa-without-consistency": (GCMSA, dict(alpha=0.0, lambda_scd=0.0, beta=0.0)),
    "maddpg": (MADDPG, {}),
}


def reference_q_with_own_action(critic, obs, buffer_actions, own_actions):
    """Q_i with agent i's stored action replaced by the actor's, first head, encoded the plain way."""
    if isinstance(critic, AgentCentredCritic):
        return critic.q_networks[0](critic._centred(obs, th.cat([obs, own_actions], -1), th.cat([obs, buffer_actions], -1)))
    stored, own = critic.trunk.encode(obs, buffer_actions), critic.trunk.encode(obs, own_actions)
    features = critic.trunk(obs, own, stored)[0]
    return critic.q_heads[0](critic._q_input(features, critic.cognition(features).mean, own_actions))


def _optimise(model, net, loss):
    net.optimizer.zero_grad()
    loss.backward()
    th.nn.utils.clip_grad_norm_(net.parameters(), model.max_grad_norm)
    net.optimizer.step()


def reference_update(model, data: JointReplayBufferSamples) -> dict[str, float]:
    """One update with the actor's step (TD3's delayed step falls on it), the plain way; its losses."""
    gcmsa = isinstance(model, GCMSA)
    model.policy.set_training_mode(True)
    losses = {}
    with folding(model._attentions):
        with th.no_grad():
            next_actions = model.actor_target(data.next_observations, extras=False).actions
            noise = th.randn_like(next_actions) * model.target_policy_noise
            next_actions = (next_actions + noise.clamp(-model.target_noise_clip, model.target_noise_clip)).clamp(-1, 1)
            next_q = functools.reduce(th.minimum, model.critic_target(data.next_observations, next_actions).q_values)
            target = data.rewards + (1 - data.dones) * model.gamma * next_q
        output = model.critic(data.observations, data.actions)
        td_loss = sum(F.mse_loss(q, target) for q in output.q_values)
        critic_loss = td_loss
        losses["td_loss"], losses["q_values"] = td_loss.item(), output.q_values[0].mean().item()
        if gcmsa:
            tcd = pairwise_kl(output.cognition).mean()
            critic_loss = critic_loss + model.alpha * tcd
            losses["tcd_loss"] = tcd.item()
        _optimise(model, model.critic, critic_loss)
        losses["critic_loss"] = critic_loss.item()

        model.critic.requires_grad_(False)
        own = model.actor(data.observations)
        pg_loss = -reference_q_with_own_action(model.critic, data.observations, data.actions, own.actions).mean()
        actor_loss = pg_loss
        losses["pg_loss"] = pg_loss.item()
        if gcmsa:
            scd = kl_divergence(own.cognition, output.cognition.detach()).mean()
            local_tcd = pairwise_kl(own.cognition).mean()
            actor_loss = actor_loss + model.lambda_scd * scd + model.beta * local_tcd
            losses["scd_loss"], losses["local_tcd_loss"] = scd.item(), local_tcd.item()
        _optimise(model, model.actor, actor_loss)
        model.critic.requires_grad_(True)
        losses["actor_loss"] = actor_loss.item()
        polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
        polyak_update(model.actor.parameters(), model.actor_target.parameters(), model.tau)
    return losses


def trained_update(model, data: JointReplayBufferSamples) -> dict[str, float]:
    """One update of ``model.train`` on ``data``, the actor's step included; its logged losses."""
    model.replay_buffer.sample = lambda *args, **kwargs: data
    model.set_logger(configure(None, []))
    model._n_updates = model.policy_delay - 1  # the next update is a delayed actor step
    model.train(1, ARENAS)
    return {key[len("train/") :]: value for key, value in model.logger.name_to_value.items()}


def _gradients(model) -> dict[str, th.Tensor]:
    named = [(f"{name}.{key}", p) for name in ("actor", "critic") for key, p in getattr(model, name).named_parameters()]
    return {key: p.grad.clone() for key, p in named if p.grad is not None}


@pytest.fixture(scope="module")
def env():
    return make_vec_env("roundup-3v1", n_envs=ARENAS, seed=0)


@pytest.mark.parametrize("case", sorted(CASES))
def test_one_update_matches_the_reference(case, env):
    algo, kwargs = CASES[case]
    th.set_num_threads(1)
    model, reference = (algo("MlpPolicy", env, seed=0, **kwargs) for _ in range(2))
    data = fixed_batch(env, ARENAS)
    start = reference.policy.state_dict()
    assert all(th.equal(value, start[key]) for key, value in model.policy.state_dict().items())

    th.manual_seed(1)
    expected = reference_update(reference, data)
    th.manual_seed(1)
    measured = trained_update(model, data)

    for key, value in expected.items():
        assert measured[key] == pytest.approx(value, rel=RTOL, abs=ATOL), key
    expected_grads, measured_grads = _gradients(reference), _gradients(model)
    assert sorted(measured_grads) == sorted(expected_grads) and expected_grads
    for key, grad in expected_grads.items():
        th.testing.assert_close(measured_grads[key], grad, rtol=RTOL, atol=ATOL, msg=key)
    updated = reference.policy.state_dict()
    for key, value in model.policy.state_dict().items():
        th.testing.assert_close(value, updated[key], rtol=RTOL, atol=ATOL, msg=key)
