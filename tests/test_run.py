"""Tiny learn() runs of every algorithm and option on both backends (sb3-contrib's test_run pattern)."""

import numpy as np
import pytest
from stable_baselines3.common.callbacks import CheckpointCallback

from sb3_roundup import GCMSA, MADDPG, make_vec_env

SHORT = dict(learning_starts=60, batch_size=16, buffer_size=5000)


@pytest.mark.parametrize("backend", ["native", "supersuit"])
@pytest.mark.parametrize("algo", [GCMSA, MADDPG])
def test_learn_on_both_backends(algo, backend):
    env = make_vec_env("roundup-3v1", n_envs=2, seed=0, backend=backend, max_steps=20)
    model = algo("MlpPolicy", env, seed=0, verbose=0, **SHORT)
    model.learn(150, log_interval=1)
    keys = model.logger.name_to_value
    assert model.num_timesteps >= 150
    assert {"train/critic_loss", "train/actor_loss", "train/td_loss", "train/q_values"} <= set(keys)
    if algo is GCMSA:
        expected = {"train/tcd_loss", "train/scd_loss", "train/local_tcd_loss"}
        expected |= {"train/attention_entropy", "train/critic_attention_entropy", "train/latent_spread"}
        assert expected <= set(keys)
        assert all(np.isfinite(keys[k]) for k in expected)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(policy_kwargs=dict(n_critics=1), target_policy_noise=0.0, policy_delay=1),  # the paper's critic
        dict(policy_kwargs=dict(n_heads=2, embed_dim=16, latent_dim=4, net_arch=[32, 32])),
        dict(exploration_noise=0.0, max_grad_norm=None, train_freq=2, gradient_steps=2),
    ],
)
def test_gcmsa_options(kwargs):
    model = GCMSA("MlpPolicy", make_vec_env("roundup-4v1", n_envs=2, seed=0, max_steps=20), seed=0, **SHORT, **kwargs)
    model.learn(200)
    assert model.num_timesteps >= 200


def test_multi_target_scenario_and_callbacks(tmp_path):
    env = make_vec_env("roundup-6v2", n_envs=1, seed=0, max_steps=15)
    model = MADDPG("MlpPolicy", env, seed=0, **SHORT)
    callback = CheckpointCallback(save_freq=20, save_path=str(tmp_path), name_prefix="maddpg")
    model.learn(130, callback=callback, progress_bar=True)
    assert any(tmp_path.glob("maddpg_*_steps.zip"))


def test_predict_is_decentralised_and_serves_any_number_of_agents():
    model = GCMSA("MlpPolicy", make_vec_env("roundup-3v1", n_envs=2, seed=0), seed=0, **SHORT)
    obs = model.env.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (6, 1) and np.all(np.abs(actions) <= 1)
    changed = obs.copy()
    changed[1:] = np.random.default_rng(0).uniform(-1, 1, changed[1:].shape)  # every other slot
    np.testing.assert_allclose(model.predict(changed, deterministic=True)[0][0], actions[0], rtol=1e-4, atol=1e-6)
    # The same actor drives a single observation, or a batch of any size.
    np.testing.assert_allclose(model.predict(obs[0], deterministic=True)[0], actions[0], rtol=1e-4, atol=1e-6)
    assert model.predict(np.repeat(obs, 5, axis=0), deterministic=True)[0].shape == (30, 1)


def test_rejects_bad_hyperparameters():
    env = make_vec_env("roundup-3v1", n_envs=1)
    with pytest.raises(ValueError, match="alpha"):
        GCMSA("MlpPolicy", env, alpha=-1.0)
    with pytest.raises(ValueError, match="policy_delay"):
        MADDPG("MlpPolicy", env, policy_delay=0)
    with pytest.raises(ValueError, match="n_heads"):
        GCMSA("MlpPolicy", env, policy_kwargs=dict(n_heads=3, embed_dim=32))


def test_tensorboard_gets_every_loss_term(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    model = GCMSA(
        "MlpPolicy",
        make_vec_env("roundup-3v1", n_envs=2, seed=0, max_steps=20),
        seed=0,
        tensorboard_log=str(tmp_path),
        **SHORT,
    )
    model.learn(150, log_interval=1)
    (run,) = tmp_path.iterdir()
    assert run.name.startswith("GCMSA")
    events = EventAccumulator(str(run))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert {"train/critic_loss", "train/tcd_loss", "train/scd_loss", "train/local_tcd_loss", "train/attention_entropy"} <= tags
    assert "rollout/ep_rew_mean" in tags
