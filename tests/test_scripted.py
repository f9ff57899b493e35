"""The scripted controller solves the task; random play does not (the calibration, in small)."""

import numpy as np

from sb3_roundup.env.config import make_config
from sb3_roundup.env.scripted import ScriptedController
from sb3_roundup.evaluation import random_policy, record_episode, run_episodes


def test_scripted_rounds_up_and_random_does_not():
    scripted = run_episodes("roundup-3v1", ScriptedController(make_config("roundup-3v1")), n_episodes=30, seed=1000)
    random = run_episodes("roundup-3v1", random_policy(0), n_episodes=30, seed=1000)
    assert scripted.success_rate >= 0.5
    assert random.success_rate <= 0.1
    assert scripted.team_reward.mean() > random.team_reward.mean()


def test_scripted_uses_walls_in_a_corner():
    # Target pinned in the south-west corner, UAVs far away: the quarter-ring formation must close it.
    cfg = make_config("roundup-3v1", target_wander_speed=0.0, max_steps=120)
    options = {
        "target_positions": [[150.0, 150.0]],
        "uav_positions": [[2000, 2000], [2200, 1500], [1500, 2200]],
        "obstacle_positions": [[1250, 1250]],
    }
    episode = record_episode(cfg, ScriptedController(cfg), seed=0, options=options)
    assert episode.success


def test_summary_reports_a_confidence_interval():
    stats = run_episodes("roundup-3v1", random_policy(1), n_episodes=10, seed=0, max_steps=20)
    summary = stats.summary()
    lo, hi = summary["success_ci95"]
    assert 0.0 <= lo <= summary["success_rate"] <= hi <= 1.0
    assert (stats.length == 20).all() and np.isfinite(stats.team_reward).all()
