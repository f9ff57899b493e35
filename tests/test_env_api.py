"""PettingZoo conventions: the API and seed tests over every preset, metadata, pickling."""

import pickle

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from sb3_roundup.env import SCENARIOS, parallel_env

pytestmark = pytest.mark.filterwarnings("ignore:ignoring unknown reset option")


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_parallel_api(scenario):
    parallel_api_test(parallel_env(scenario), num_cycles=300)


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_parallel_seed(scenario):
    parallel_seed_test(lambda: parallel_env(scenario), num_cycles=300)


def test_metadata_and_cached_spaces():
    env = parallel_env("roundup-3v1")
    assert env.metadata["name"] == "roundup_v0" and env.metadata["is_parallelizable"]
    assert "rgb_array" in env.metadata["render_modes"]
    assert env.observation_space("uav_0") is env.observation_space("uav_2")
    assert env.action_space("uav_1") is env.action_space("uav_1")
    assert env.observation_space("uav_0").shape == (env.layout.size,) == (29,)


def test_ezpickle_round_trip_keeps_the_arguments():
    env = parallel_env("roundup-6v2", max_steps=17)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.config == env.config and clone.possible_agents == env.possible_agents


def test_all_agents_end_together_and_agents_empty_after():
    env = parallel_env("roundup-3v1", max_steps=5)
    env.reset(seed=1)
    for _ in range(5):
        _, _, term, trunc, infos = env.step({a: np.zeros(1, np.float32) for a in env.agents})
    assert all(trunc.values()) and not any(term.values())
    assert env.agents == []
    assert all(info["TimeLimit.truncated"] for info in infos.values())
    assert infos["uav_0"]["team_episode"]["l"] == 5
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_bad_actions_are_refused():
    env = parallel_env("roundup-3v1")
    env.reset(seed=0)
    good = {a: np.zeros(1, np.float32) for a in env.agents}
    with pytest.raises(ValueError, match="missing"):
        env.step({"uav_0": np.zeros(1)})
    with pytest.raises(ValueError, match="NaN"):
        env.step({**good, "uav_1": np.array([np.nan])})
    with pytest.raises(ValueError, match="shape"):
        env.step({a: np.zeros(2) for a in env.agents})


def test_render_rgb_array():
    env = parallel_env("roundup-3v1", render_mode="rgb_array")
    env.reset(seed=0)
    env.step({a: np.ones(1, np.float32) for a in env.agents})
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert image.std() > 0  # not a blank canvas
    with pytest.raises(ValueError, match="render_mode"):
        parallel_env("roundup-3v1", render_mode="video")
