"""The two SB3 views: the same truth on both backends, slot order, seeding through SB3's paths."""

import numpy as np
import pytest
from stable_baselines3 import TD3
from stable_baselines3.common.vec_env import VecMonitor

from sb3_roundup import make_vec_env
from sb3_roundup.env.config import make_config
from sb3_roundup.env.scripted import ScriptedController


def _scripted_actions(obs, cfg, n_arenas):
    return ScriptedController(cfg)(obs.reshape(n_arenas, cfg.n_uavs, -1)).reshape(-1, 1).astype(np.float32)


@pytest.mark.parametrize("scenario, max_steps", [("roundup-3v1", 200), ("roundup-4v1", 100)])
def test_native_and_supersuit_hand_sb3_the_same_truth(scenario, max_steps):
    n_arenas, cfg = 3, make_config(scenario, max_steps=max_steps)
    native = make_vec_env(scenario, n_envs=n_arenas, seed=5, max_steps=max_steps)
    supersuit = make_vec_env(scenario, n_envs=n_arenas, seed=5, backend="supersuit", max_steps=max_steps)
    obs_n, obs_s = native.reset(), supersuit.reset()
    np.testing.assert_array_equal(obs_n, obs_s)
    rng = np.random.default_rng(0)
    ends = {"terminated": 0, "truncated": 0}
    for _ in range(320):
        # Arena 0 plays randomly (time limits), the others scripted (successes, so terminations).
        actions = _scripted_actions(obs_n, cfg, n_arenas)
        actions[: cfg.n_uavs] = rng.uniform(-1, 1, (cfg.n_uavs, 1))
        obs_n, rew_n, done_n, info_n = native.step(actions)
        obs_s, rew_s, done_s, info_s = supersuit.step(actions)
        np.testing.assert_array_equal(obs_n, obs_s)
        np.testing.assert_array_equal(rew_n, rew_s)
        np.testing.assert_array_equal(done_n.astype(bool), done_s.astype(bool))
        for a, b in zip(info_n, info_s, strict=True):
            assert a.keys() == b.keys()
            assert a["is_success"] == b["is_success"] and a["episode_step"] == b["episode_step"]
            assert a.get("TimeLimit.truncated") == b.get("TimeLimit.truncated")
            if "terminal_observation" in a:
                np.testing.assert_array_equal(a["terminal_observation"], b["terminal_observation"])
                assert a["team_episode"] == b["team_episode"]
                ends["truncated" if a["TimeLimit.truncated"] else "terminated"] += 1
    assert ends["terminated"] > 0 and ends["truncated"] > 0, ends  # both kinds of boundary were crossed


def test_episode_end_infos_are_the_full_infos_of_the_slots_that_end():
    n_arenas, cfg = 3, make_config("roundup-3v1", max_steps=60)
    full = make_vec_env("roundup-3v1", n_envs=n_arenas, seed=2, max_steps=60)
    lean = make_vec_env("roundup-3v1", n_envs=n_arenas, seed=2, max_steps=60, step_infos="episode_end")
    obs_f, obs_l = full.reset(), lean.reset()
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(130):
        actions = _scripted_actions(obs_f, cfg, n_arenas)
        actions[: cfg.n_uavs] = rng.uniform(-1, 1, (cfg.n_uavs, 1))
        obs_f, rew_f, done_f, info_f = full.step(actions)
        obs_l, rew_l, done_l, info_l = lean.step(actions)
        np.testing.assert_array_equal(obs_f, obs_l)
        np.testing.assert_array_equal(rew_f, rew_l)
        np.testing.assert_array_equal(done_f, done_l)
        for done, a, b in zip(done_f, info_f, info_l, strict=True):
            if not done:
                assert b == {}
                continue
            ended += 1
            assert a.keys() == b.keys()
            np.testing.assert_array_equal(a.pop("terminal_observation"), b.pop("terminal_observation"))
            assert a == b
    assert ended >= 2 * cfg.n_uavs  # the random arena's time limit and the scripted arenas' successes


def test_step_infos_must_be_known():
    with pytest.raises(ValueError, match="step_infos='sometimes'.*every_step.*episode_end"):
        make_vec_env("roundup-3v1", step_infos="sometimes")


def test_slot_order_is_arena_major():
    env = make_vec_env("roundup-4v1", n_envs=2, seed=0)
    obs = env.reset()
    assert obs.shape == (8, env.layout.size)
    np.testing.assert_array_equal(obs.reshape(2, 4, -1), env.core.observations())


@pytest.mark.parametrize("backend", ["native", "supersuit"])
def test_seeding_through_sb3(backend):
    # SuperSuit 3.11 + SB3 2.9 raise AttributeError here without our mend.
    first = TD3("MlpPolicy", make_vec_env("roundup-3v1", n_envs=2, backend=backend), seed=0, learning_starts=10)
    second = TD3("MlpPolicy", make_vec_env("roundup-3v1", n_envs=2, backend=backend), seed=0, learning_starts=10)
    np.testing.assert_array_equal(first.env.reset(), second.env.reset())
    first.set_random_seed(1)
    second.set_random_seed(1)
    np.testing.assert_array_equal(first.env.reset(), second.env.reset())
    env = make_vec_env("roundup-3v1", n_envs=2, backend=backend)
    seeds = env.seed(3)
    assert list(seeds) == [3, 3, 3, 4, 4, 4]
    a = env.reset()
    env.seed(3)
    np.testing.assert_array_equal(a, env.reset())
    env.seed(4)
    assert not np.array_equal(a, env.reset())


def test_vec_monitor_counts_each_agent_and_team_figures_are_in_infos():
    env = VecMonitor(make_vec_env("roundup-3v1", n_envs=2, seed=0, max_steps=10))
    env.reset()
    for _ in range(10):
        _, _, dones, infos = env.step(np.zeros((6, 1), np.float32))
    assert dones.all()
    per_agent = [info["episode"]["r"] for info in infos[:3]]
    assert infos[0]["team_episode"]["r"] == pytest.approx(sum(per_agent), rel=1e-4)


def test_bad_arguments_and_actions():
    with pytest.raises(ValueError, match="backend"):
        make_vec_env("roundup-3v1", backend="ray")
    with pytest.raises(ValueError, match="n_envs"):
        make_vec_env("roundup-3v1", n_envs=0)
    env = make_vec_env("roundup-3v1", n_envs=2, seed=0)
    env.reset()
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((5, 1)))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full((6, 1), np.nan))


def test_options_place_entities_on_the_native_view():
    env = make_vec_env("roundup-3v1", n_envs=2, seed=0)
    env.set_options({"target_positions": [[1234.0, 567.0]]})
    env.reset()
    assert np.allclose(env.core.target_pos[:, 0], [1234.0, 567.0])
    with pytest.raises(ValueError, match="one per arena"):
        env.set_options([{}, {}, {}])
