"""Save / load round trips, reproducibility, and clear errors on an env that does not fit."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sb3_roundup import GCMSA, MADDPG, make_vec_env

SHORT = dict(learning_starts=60, batch_size=16, buffer_size=5000)


def params(model):
    return {k: v.clone() for k, v in model.policy.state_dict().items()}


@pytest.mark.parametrize("algo", [GCMSA, MADDPG])
def test_save_load_round_trip(algo, tmp_path):
    env = make_vec_env("roundup-3v1", n_envs=2, seed=0, max_steps=20)
    model = algo("MlpPolicy", env, seed=0, **SHORT)
    model.learn(150)
    obs = env.reset()
    before_actions = model.predict(obs, deterministic=True)[0]
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")

    loaded = algo.load(tmp_path / "model.zip", env=make_vec_env("roundup-3v1", n_envs=2, seed=1, max_steps=20))
    for key, value in params(model).items():
        assert th.equal(value, loaded.policy.state_dict()[key]), key
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], before_actions)
    assert (loaded.n_agents, loaded.obs_layout) == (model.n_agents, model.obs_layout)

    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    assert loaded.replay_buffer.size() == model.replay_buffer.size()
    np.testing.assert_array_equal(loaded.replay_buffer.observations, model.replay_buffer.observations)
    loaded.learn(60, reset_num_timesteps=False)  # training goes on after load
    assert loaded.num_timesteps > model.num_timesteps

    alone = algo.load(tmp_path / "model.zip")  # no env: predict only
    np.testing.assert_array_equal(alone.predict(obs, deterministic=True)[0], before_actions)


def test_save_is_atomic_and_appends_zip(tmp_path):
    model = MADDPG("MlpPolicy", make_vec_env("roundup-3v1", n_envs=1), seed=0, **SHORT)
    model.save(tmp_path / "ckpt")
    model.save(tmp_path / "ckpt")  # replaces the earlier save in one rename
    model.save_replay_buffer(tmp_path / "buffer")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["buffer.pkl", "ckpt.zip"]  # no temporary left
    assert MADDPG.load(tmp_path / "ckpt").n_agents == 3


def test_load_onto_another_layout_is_refused(tmp_path):
    model = GCMSA("MlpPolicy", make_vec_env("roundup-3v1", n_envs=1), seed=0, **SHORT)
    model.save(tmp_path / "gcmsa.zip")
    with pytest.raises(ValueError, match="3 agents per arena.*4 agents"):
        GCMSA.load(tmp_path / "gcmsa.zip", env=make_vec_env("roundup-4v1", n_envs=1))
    with pytest.raises(ValueError, match="3 agents per arena"):
        model.set_env(make_vec_env("roundup-3v1", n_envs=1, n_obstacles=0))


@pytest.mark.parametrize("algo", [GCMSA, MADDPG])
def test_two_seeded_runs_are_identical(algo):
    def run():
        model = algo("MlpPolicy", make_vec_env("roundup-3v1", n_envs=2, max_steps=20), seed=3, **SHORT)
        model.learn(150)
        return params(model)

    first, second = run(), run()
    for key in first:
        assert th.equal(first[key], second[key]), key


class _SlotsEnv(VecEnv):
    """A VecEnv that claims ``n_agents`` agents per arena over ``n_slots`` slots."""

    def __init__(self, n_slots, n_agents):
        template = make_vec_env("roundup-3v1", n_envs=1)
        self.n_agents, self.layout = n_agents, template.layout
        self.render_mode = None
        super().__init__(n_slots, template.observation_space, template.action_space)

    def reset(self):
        return np.zeros((self.num_envs, self.layout.size), np.float32)

    def step_async(self, actions):
        pass

    def step_wait(self):
        raise NotImplementedError

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name)] * self.num_envs

    def set_attr(self, attr_name, value, indices=None):
        pass

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return []

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * self.num_envs


def test_envs_that_do_not_form_arenas_are_refused():
    with pytest.raises(ValueError, match="not a multiple of n_agents=3"):
        GCMSA("MlpPolicy", _SlotsEnv(4, 3))
    with pytest.raises(ValueError, match="at least 2 agents"):
        MADDPG("MlpPolicy", _SlotsEnv(4, 1))
    import gymnasium as gym

    with pytest.raises(ValueError, match="make_vec_env"):
        GCMSA("MlpPolicy", DummyVecEnv([lambda: gym.make("Pendulum-v1")]))
