"""GCMSA learns: on the easy setting, about a minute of CPU training gives a clearly non-trivial
success rate over evaluation episodes, where random play never succeeds.

The bar is learning, not a score (benchmarks/easy_learning.py measures those): 0.58 here on the
machine that set it, 0.3 required, so that another CPU's last-bit differences cannot fail it."""

from sb3_roundup import GCMSA, make_vec_env
from sb3_roundup.env.config import EASY_SETTING
from sb3_roundup.evaluation import model_policy, random_policy, run_episodes


def test_gcmsa_learns_to_round_up_on_the_easy_setting():
    env = make_vec_env("roundup-3v1", n_envs=4, seed=0, **EASY_SETTING)
    model = GCMSA("MlpPolicy", env, seed=0, learning_starts=2000)
    model.learn(36_000)
    trained = run_episodes("roundup-3v1", model_policy(model), n_episodes=50, seed=10_000, **EASY_SETTING)
    random = run_episodes("roundup-3v1", random_policy(0), n_episodes=50, seed=10_000, **EASY_SETTING)
    assert random.success_rate == 0.0
    assert trained.success_rate >= 0.3, trained.summary()
    assert trained.team_reward.mean() > random.team_reward.mean() + 20
