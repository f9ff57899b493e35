"""Both centralised critics: relabelling the agents relabels their Q values, and the one-pass
Q_i(o, a_-i, mu(o_i)) of the policy gradient equals the critic evaluated with a_i replaced."""

import numpy as np
import pytest
import torch as th

from sb3_roundup import GCMSA, MADDPG, make_vec_env

SCENARIOS = ["roundup-3v1", "roundup-6v2"]


def joint_batch(scenario, arenas=6, seed=0):
    """Observations ``(B, N, obs)`` of real arenas after some random flight, and random actions ``(B, N, 1)``."""
    env = make_vec_env(scenario, n_envs=arenas, seed=seed)
    obs = env.reset()
    rng = np.random.default_rng(seed)
    for _ in range(30):
        obs, *_ = env.step(rng.uniform(-1, 1, (env.num_envs, 1)))
    n = env.n_agents
    obs = th.as_tensor(obs, dtype=th.float32).reshape(arenas, n, -1)
    actions = th.as_tensor(rng.uniform(-1, 1, (arenas, n, 1)), dtype=th.float32)
    return env, obs, actions


CRITICS = {
    "GCMSA": (GCMSA, {}),
    "MADDPG": (MADDPG, {}),
}


@pytest.mark.parametrize("name", sorted(CRITICS))
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_permuting_the_agents_permutes_the_q_values(name, scenario):
    env, obs, actions = joint_batch(scenario)
    algo, kwargs = CRITICS[name]
    model = algo("MlpPolicy", env, seed=0, **kwargs)
    model.policy.set_training_mode(False)  # the Q heads read the cognition's mean, not a sample
    critic = model.critic
    perm = th.as_tensor(np.random.default_rng(1).permutation(obs.shape[1]))
    with th.no_grad():
        q = critic(obs, actions, extras=False).q_values
        q_perm = critic(obs[:, perm], actions[:, perm], extras=False).q_values
    for head, head_perm in zip(q, q_perm, strict=True):
        assert th.allclose(head_perm, head[:, perm], atol=1e-5)
        assert head.std() > 0  # the Q values differ between agents, so the check has teeth


@pytest.mark.parametrize("name", sorted(CRITICS))
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_own_action_q_matches_the_full_joint_evaluation(name, scenario):
    env, obs, actions = joint_batch(scenario)
    algo, kwargs = CRITICS[name]
    model = algo("MlpPolicy", env, seed=0, **kwargs)
    model.policy.set_training_mode(False)
    with th.no_grad():
        own = model.actor(obs).actions
        fast = model.critic.q_with_own_action(obs, actions, own)
        for i in range(obs.shape[1]):
            joint = actions.clone()
            joint[:, i] = own[:, i]
            slow = model.critic(obs, joint).q_values[0][:, i]
            assert th.allclose(fast[:, i], slow, atol=1e-5)
