"""The reduction view: a two-target preset's observations shown as roundup-4v1's, for any policy."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3

from sb3_roundup import GCMSA, MADDPG, make_vec_env
from sb3_roundup.env.config import make_config
from sb3_roundup.env.observation import ObservationLayout, build_observations
from sb3_roundup.env.views import VIEWS, ReductionView, ViewedVecEnv, parse_view, view_name
from sb3_roundup.evaluation import model_policy, run_episodes, viewed_policy

DATA = Path(__file__).parent / "data"
ZOO = Path(__file__).parents[1] / "zoo" / "models"
SIDE = 4000.0


def observe(uavs, targets, known, caught=None, obstacle=(3500.0, 3500.0), side=SIDE):
    """One arena's observations ``(N, size)`` from hand-placed UAVs (headings 0) and targets."""
    uavs, targets = np.array(uavs, float)[None], np.array(targets, float)[None]
    caught = np.zeros(targets.shape[1], bool) if caught is None else np.array(caught)
    return build_observations(
        uavs,
        np.zeros(uavs.shape[:2]),
        targets,
        np.zeros(targets.shape[:2]),
        np.array(known)[None],
        caught[None],
        np.array([obstacle], float)[None],
        side,
        150.0,
        30.0,
    )[0]


def bound(view, n_uavs, n_targets, side=SIDE):
    return view.bind(make_config("roundup-6v2", n_uavs=n_uavs, n_targets=n_targets, arena_size=side))


def test_the_nearest_known_target_is_shown_and_an_unknown_one_never():
    uavs = [(1000, 1000), (3000, 3000), (1000, 3000), (3000, 1000), (2000, 2000), (2500, 2500)]
    targets = [(1200, 1000), (900, 1000)]  # the second is nearer to UAV 0
    view = bound(ReductionView(n_uavs=4, n_targets=1), 6, 2)
    out_layout, source = view.layout, view.source
    both = observe(uavs, targets, known=[True, True])
    shown = out_layout.targets.take(view(both))[0, 0]
    np.testing.assert_array_equal(shown, source.targets.take(both)[0, 1])  # the nearer, as the env encoded it
    only_first = observe(uavs, targets, known=[True, False])
    np.testing.assert_array_equal(out_layout.targets.take(view(only_first))[0, 0], source.targets.take(only_first)[0, 0])
    none = observe(uavs, targets, known=[False, False])
    np.testing.assert_array_equal(out_layout.targets.take(view(none))[..., 0, :], 0.0)  # roundup-4v1 before detection
    caught = observe(uavs, targets, known=[True, True], caught=[False, True])  # the nearer one is caught: the other
    np.testing.assert_array_equal(out_layout.targets.take(view(caught))[0, 0], source.targets.take(caught)[0, 0])


def test_the_nearest_teammates_are_shown_in_index_order_the_lower_index_first_on_a_tie():
    # UAV 0 at the centre; teammates 1..5 at distances 300, 100, 500, 100, 200.
    uavs = [(2000, 2000), (2300, 2000), (2000, 2100), (2000, 2500), (1900, 2000), (2000, 1800)]
    view = bound(ReductionView(n_uavs=4, n_targets=1), 6, 1)
    obs = observe(uavs, [(500, 500)], known=[False])
    mates = view.source.teammates.take(obs)[0]  # teammates 1..5 of UAV 0
    np.testing.assert_array_equal(view.layout.teammates.take(view(obs))[0], mates[[1, 3, 4]])  # 100, 100, 200 m
    tie = observe([(2000, 2000), (2100, 2000), (1900, 2000), (2000, 2100), (2000, 1900), (2500, 2500)], [(500, 500)], [False])
    np.testing.assert_array_equal(view.layout.teammates.take(view(tie))[0], view.source.teammates.take(tie)[0][:3])


def test_lengths_are_shown_in_another_sides_units_and_clipped_positions_are_not():
    uavs = [(500, 500), (3600, 3600), (1000, 3000), (3000, 1000)]
    view = bound(ReductionView(n_uavs=4, n_targets=1, arena_size=2500.0), 4, 1)
    obs = observe(uavs, [(600, 500)], known=[True])
    out, layout = view(obs), view.layout
    factor = SIDE / 2500.0
    np.testing.assert_array_equal(layout.own.take(out), layout.own.take(obs))  # x, y in the arena and the heading
    np.testing.assert_allclose(layout.walls.take(out), np.minimum(layout.walls.take(obs) * factor, 1.0), rtol=1e-6)
    target, raw = layout.targets.take(out)[0, 0], layout.targets.take(obs)[0, 0]
    np.testing.assert_allclose(target[:3], raw[:3] * factor, rtol=1e-6)  # dx, dy, distance
    np.testing.assert_array_equal(target[3:], raw[3:])  # heading, known, caught
    mates = layout.teammates.take(out)[..., :2]  # UAVs 0 and 1 are 3100 m apart in x and y: beyond 2500 m units
    assert mates.max() == 1.0 and mates.min() == -1.0 and np.abs(layout.teammates.take(obs)[..., :2]).max() < 1.0
    obstacle, raw_obstacle = layout.obstacles.take(out)[0, 0], layout.obstacles.take(obs)[0, 0]
    np.testing.assert_allclose(obstacle[2:], np.minimum(raw_obstacle[2:] * factor, 1.0), rtol=1e-6)  # surface distance, radius


def test_while_a_target_is_unfound_a_uav_with_enough_teammates_nearer_the_known_one_searches():
    # Target 0 known at (2000, 2000); UAVs 1-4 are nearer to it than UAV 0 is; UAV 5 is the farthest.
    uavs = [(1000, 2000), (2000, 2100), (2100, 2000), (1900, 2000), (2000, 1900), (200, 200)]
    view = bound(ReductionView(n_uavs=4, n_targets=1, pursuit_capacity=4), 6, 2)
    searching = observe(uavs, [(2000, 2000), (3500, 500)], known=[True, False])
    shown = view.layout.targets.take(view(searching))[..., 0, :]
    np.testing.assert_array_equal(shown[0], 0.0)  # UAV 0 has four teammates nearer: it searches
    np.testing.assert_array_equal(shown[5], 0.0)  # as does UAV 5 (five nearer)
    assert (shown[1:5, 5] == 1.0).all()  # UAVs 1-4 pursue it
    found = observe(uavs, [(2000, 2000), (3500, 500)], known=[True, True])  # nothing left to find: no capacity
    assert (view.layout.targets.take(view(found))[..., 0, 5] == 1.0).all()
    assert view(found)[0].tolist() != view(searching)[0].tolist()
    five = bound(ReductionView(n_uavs=4, n_targets=1, pursuit_capacity=5), 6, 2)
    assert (five.layout.targets.take(five(searching))[..., 0, 5] == [1, 1, 1, 1, 1, 0]).all()  # UAV 0 has only four nearer


def test_the_reexpressed_shipped_models_act_as_the_actor_options_did():
    """``tests/data/as4v1_reference.npz``: observations of roundup-6v2 / 8v2 episodes (no target known, one,
    both, one caught) and the actions of the shipped models as saved before the view, whose actor
    carried the options nearest_target_only, length_scale=1.6, nearest_teammates=3, pursuit_capacity=4."""
    reference = np.load(DATA / "as4v1_reference.npz")
    for env_id in ("roundup-6v2", "roundup-8v2"):
        model = GCMSA.load(ZOO / "gcmsa" / env_id / "model.zip")
        view = VIEWS["as-4v1"].bind(make_config(env_id))
        obs = reference[f"{env_id}/obs"]
        known = view.source.targets.take(obs)[..., 5].sum(axis=-1)
        assert set(known.tolist()) == {0.0, 1.0, 2.0}  # every stage of an episode is in the sample
        actions, _ = model.predict(view(obs), deterministic=True)
        np.testing.assert_allclose(actions.reshape(-1), reference[f"{env_id}/actions"], atol=1e-6)


@pytest.mark.parametrize("algo", [GCMSA, MADDPG])
def test_the_shipped_roundup_4v1_models_round_up_both_targets_of_roundup_6v2_through_the_view(algo):
    model = algo.load(ZOO / algo.__name__.lower() / "roundup-4v1" / "model.zip")
    config = make_config("roundup-6v2")
    policy = viewed_policy(model_policy(model), VIEWS["as-4v1"].bind(config))
    stats = run_episodes(config, policy, n_episodes=20, seed=6_000_000)
    assert stats.caught.mean() > 1.0 and stats.success.any()  # both targets in some episodes, one in most
    with pytest.raises(ValueError, match="reads 51"):
        VIEWS["as-4v1"].bind(config)(np.zeros((2, 6, 30), np.float32))


def test_algorithms_train_through_the_view_with_the_arenas_and_agents_kept():
    env = ViewedVecEnv(make_vec_env("roundup-6v2", n_envs=2, seed=0, max_steps=5), VIEWS["as-4v1"])
    four = ObservationLayout.build(4, 1, 1)
    assert env.observation_space.shape == (four.size,) and env.num_envs == 12
    obs = env.reset()
    assert obs.shape == (12, four.size)
    for _ in range(5):  # the episode ends on the fifth step: its terminal observations are viewed too
        obs, _, dones, infos = env.step(np.zeros((12, 1), np.float32))
    assert dones.all() and all(info["terminal_observation"].shape == (four.size,) for info in infos)
    gcmsa = GCMSA("MlpPolicy", env, seed=0, learning_starts=30, batch_size=8, buffer_size=1000).learn(60)
    assert (gcmsa.n_agents, gcmsa.obs_layout) == (6, four)
    TD3("MlpPolicy", env, seed=0, learning_starts=30, batch_size=8, buffer_size=1000).learn(60)


def test_a_view_is_named_or_written_out_and_bad_ones_are_refused_with_what_is_allowed():
    assert parse_view("as-4v1") is VIEWS["as-4v1"] and parse_view(None) is None
    spec = {"n_uavs": 3, "n_targets": 1}
    assert parse_view(spec) == ReductionView(3, 1) == parse_view(json.dumps(spec))
    assert view_name(VIEWS["as-4v1"]) == "as-4v1" and view_name(ReductionView(3, 1))["n_uavs"] == 3
    with pytest.raises(ValueError, match=r"unknown view 'as-3v1'; allowed: \['as-4v1'\]"):
        parse_view("as-3v1")
    with pytest.raises(ValueError, match=r"view field\(s\) \['uavs'\] are unknown"):
        parse_view({"uavs": 3, "n_targets": 1})
    with pytest.raises(ValueError, match="view n_targets=0 is invalid: must be an integer >= 1"):
        ReductionView(4, 0)
    with pytest.raises(ValueError, match="view arena_size=-1 is invalid"):
        ReductionView(4, 1, arena_size=-1)
    with pytest.raises(ValueError, match="cannot show a preset of 3 UAVs and 1 target"):
        VIEWS["as-4v1"].bind(make_config("roundup-3v1"))


def test_a_checkpoint_with_the_retired_actor_options_on_is_refused_with_where_they_went(tmp_path):
    model = GCMSA("MlpPolicy", make_vec_env("roundup-6v2", n_envs=1, seed=0), seed=0)
    model.policy_kwargs = {**model.policy_kwargs, "nearest_target_only": True}  # as an earlier release saved it
    model.save(tmp_path / "old")
    with pytest.raises(ValueError, match="nearest_target_only=True, which this release no longer has: it is the observation"):
        GCMSA.load(tmp_path / "old.zip")
    model.policy_kwargs = {**model.policy_kwargs, "nearest_target_only": False, "cognition_on_path": True}  # off: dropped
    model.save(tmp_path / "off")
    loaded = GCMSA.load(tmp_path / "off.zip")
    for key, value in model.actor.state_dict().items():
        assert th.equal(loaded.actor.state_dict()[key], value)
