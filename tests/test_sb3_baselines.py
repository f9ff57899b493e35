"""SB3's own algorithms train unchanged on the vectorised view, as parameter-shared independent learners."""

import pytest
from sb3_contrib import TQC
from stable_baselines3 import DDPG, PPO, SAC, TD3
from stable_baselines3.common.vec_env import VecMonitor

from sb3_roundup import make_vec_env


@pytest.mark.parametrize("backend", ["native", "supersuit"])
@pytest.mark.parametrize("algo", [TD3, SAC, DDPG, TQC, PPO])
def test_sb3_algorithms_train_on_the_view(algo, backend):
    env = VecMonitor(make_vec_env("roundup-3v1", n_envs=2, seed=0, backend=backend, max_steps=20))
    small = dict(policy_kwargs=dict(net_arch=[32, 32]), seed=0)
    if algo is PPO:
        model = algo("MlpPolicy", env, n_steps=32, batch_size=48, n_epochs=1, **small)
    else:
        model = algo("MlpPolicy", env, learning_starts=50, batch_size=32, buffer_size=2000, **small)
    model.learn(300)
    assert model.num_timesteps >= 300
    assert len(model.ep_info_buffer) > 0  # VecMonitor saw whole (per-agent) episodes
