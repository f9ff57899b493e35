"""The batched simulator: kinematics, placement, detection, capture, episode ends, reproducibility."""

import numpy as np
import pytest

from sb3_roundup.env.config import make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.observation import ObservationLayout

CFG = make_config("roundup-3v1")


def core_with(options=None, cfg=CFG, seed=0):
    core = RoundupCore(cfg, 1)
    core.reset_arenas([0], seeds=[seed], options=[options])
    return core


def test_eq_12_13_constant_speed_and_clipped_heading_rate():
    core = core_with(
        {
            "uav_positions": [[500, 500], [1500, 500], [500, 1500]],
            "uav_headings": [0.0, 0.0, 0.0],
            "target_positions": [[2000, 2000]],
        }
    )
    start = core.uav_pos.copy()
    core.step(np.array([[0.0, 1.0, 5.0]]))  # 5.0 is clipped to the maximum heading rate
    step = CFG.uav_speed * CFG.dt
    assert np.allclose(np.linalg.norm(core.uav_pos - start, axis=-1), step)
    assert np.allclose(core.uav_heading[0], [0.0, CFG.max_turn_per_step, CFG.max_turn_per_step])


def test_uavs_stay_in_the_arena_and_slide_along_walls():
    core = core_with(
        {
            "uav_positions": [[40, 1000], [1000, 1000], [1000, 2000]],
            "uav_headings": [np.pi, 0, 0],
            "target_positions": [[2000, 300]],
        }
    )
    for _ in range(5):
        core.step(np.zeros((1, 3)))
    assert core.uav_pos[0, 0, 0] == pytest.approx(CFG.uav_radius)


def test_obstacle_pushes_uav_out_and_penalises():
    cfg = CFG.replace(reward_obstacle=0.0, reward_distance=0.0, reward_angle=0.0, reward_boundary=0.0)
    opts = {
        "uav_positions": [[1000, 1000], [300, 300], [300, 2200]],
        "uav_headings": [0, 0, 0],
        "obstacle_positions": [[1200, 1000]],
        "target_positions": [[2200, 2200]],
    }
    core = core_with(opts, cfg)
    rewards = []
    for _ in range(4):
        rewards.append(core.step(np.zeros((1, 3))).rewards[0, 0])
    gap = np.linalg.norm(core.uav_pos[0, 0] - core.obstacle_pos[0, 0])
    assert gap >= cfg.obstacle_radius + cfg.uav_radius - 1e-9
    assert min(rewards) == pytest.approx(-cfg.reward_collision)


@pytest.mark.parametrize("scenario", ["roundup-3v1", "roundup-8v2"])
def test_random_placement_keeps_bodies_apart(scenario):
    cfg = make_config(scenario)
    core = RoundupCore(cfg, 200)
    core.reset_arenas(range(200), seeds=list(range(200)))
    obstacle = core.obstacle_pos[:, 0]
    uav_obs = np.linalg.norm(core.uav_pos - obstacle[:, None], axis=-1)
    tgt_obs = np.linalg.norm(core.target_pos - obstacle[:, None], axis=-1)
    assert (uav_obs >= cfg.obstacle_radius + cfg.uav_radius).all()
    assert (tgt_obs >= cfg.obstacle_radius + cfg.target_radius).all()
    pair = np.linalg.norm(core.uav_pos[:, :, None] - core.uav_pos[:, None], axis=-1) + np.eye(cfg.n_uavs) * 1e9
    assert (pair >= 2 * cfg.uav_radius).all()
    uav_tgt = np.linalg.norm(core.uav_pos[:, :, None] - core.target_pos[:, None], axis=-1)
    assert (uav_tgt >= cfg.detection_range).all()  # every episode starts with a search
    assert not core.known.any()


def test_detection_is_shared_and_sticky():
    core = core_with(
        {
            "uav_positions": [[1000, 1000], [200, 200], [200, 2300]],
            "uav_headings": [0, 0, 0],
            "target_positions": [[1400, 1000]],
            "target_headings": [0.0],
        }
    )
    obs = core.observations()[0]
    lay = core.layout
    known = lay.targets.take(obs)[:, 0, lay.field_index("targets", "known")]
    assert known.tolist() == [1.0, 1.0, 1.0]  # UAV 0 sees it, all know it
    far = lay.targets.take(obs)[1, 0]
    assert far[lay.field_index("targets", "distance")] > 0
    for _ in range(3):
        core.step(np.array([[1.0, 0.0, 0.0]]))
    assert core.known.all()


def test_unknown_target_token_is_zero():
    core = core_with({"uav_positions": [[200, 200], [400, 200], [200, 400]], "target_positions": [[2200, 2200]]})
    tokens = core.layout.targets.take(core.observations()[0])
    assert not tokens.any()


def test_capture_terminates_with_success_reward_and_caught_target_stays():
    target = np.array([1250.0, 1250.0])
    angles = np.radians([90, 210, 330])
    uavs = target + 150.0 * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    core = core_with({"uav_positions": uavs, "uav_headings": angles + np.pi / 2, "target_positions": [target]})
    result = core.step(np.full((1, 3), 0.0))
    assert result.terminated[0] and not result.truncated[0]
    assert result.newly_caught[0, 0]
    assert (result.rewards > CFG.reward_success - 2).all()
    info = core.slot_infos(result)[0]
    assert info["is_success"] and info["TimeLimit.truncated"] is False and info["team_episode"]["is_success"]


def test_two_targets_one_caught_stays_caught_episode_goes_on():
    cfg = make_config("roundup-6v2")
    t0, t1 = np.array([1000.0, 1000.0]), np.array([3000.0, 3000.0])
    angles = np.radians([90, 210, 330])
    ring = t0 + 150.0 * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    others = np.array([[300.0, 3700.0], [600.0, 3700.0], [900.0, 3700.0]])
    core = core_with(
        {
            "uav_positions": np.vstack([ring, others]),
            "uav_headings": np.r_[angles + np.pi / 2, 0, 0, 0],
            "target_positions": [t0, t1],
        },
        cfg,
    )
    result = core.step(np.zeros((1, 6)))
    assert result.newly_caught[0].tolist() == [True, False] and not result.terminated[0]
    frozen = core.target_pos[0, 0].copy()
    for _ in range(10):
        result = core.step(np.ones((1, 6)))
        assert core.caught[0, 0] and not result.newly_caught[0, 0]
    assert np.allclose(core.target_pos[0, 0], frozen)
    assert core.slot_infos(result)[5]["targets_caught"] == (True, False)


def test_a_caught_target_leaves_the_observation_but_for_its_flag():
    cfg = make_config("roundup-6v2")
    t0, t1 = np.array([1000.0, 1000.0]), np.array([1500.0, 1000.0])
    angles = np.radians([90, 210, 330])
    ring = t0 + 150.0 * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    core = core_with(
        {
            "uav_positions": np.vstack([ring, [[3000.0, 3700.0], [3300.0, 3700.0], [3600.0, 3700.0]]]),
            "uav_headings": np.r_[angles + np.pi / 2, 0, 0, 0],
            "target_positions": [t0, t1],
        },
        cfg,
    )
    core.step(np.zeros((1, 6)))
    assert core.caught[0].tolist() == [True, False] and core.known[0].all()  # both detected, the first caught
    lay = core.layout
    tokens = lay.targets.take(core.observations()[0])  # (N, M, 7)
    caught_flag, known_flag = lay.field_index("targets", "caught"), lay.field_index("targets", "known")
    assert (tokens[:, 0, caught_flag] == 1).all() and (tokens[:, 1, caught_flag] == 0).all()
    assert (tokens[:, 1, known_flag] == 1).all() and tokens[:, 1, :2].any()  # the other target as before
    others = [f for f in range(tokens.shape[-1]) if f != caught_flag]
    assert not tokens[:, 0, others].any()


def test_target_escapes_from_a_lone_uav():
    opts = {
        "uav_positions": [[1000, 1250], [200, 200], [200, 2300]],
        "uav_headings": [0, 0, 0],
        "target_positions": [[1200, 1250]],
    }
    core = core_with({**opts, "target_headings": [0.0], "obstacle_positions": [[1250, 500]]})
    for _ in range(6):
        core.step(np.zeros((1, 3)))
    # It ran east at escape speed, faster than the UAV chasing it.
    assert core.target_pos[0, 0, 0] == pytest.approx(1200 + 6 * CFG.target_speed * CFG.dt, rel=0.05)
    assert core.target_pos[0, 0, 0] - core.uav_pos[0, 0, 0] > 200


def test_same_seed_same_episode_and_batch_independence():
    def run(n_arenas):
        core = RoundupCore(CFG, n_arenas)
        core.reset_arenas(range(n_arenas), seeds=[7 + k for k in range(n_arenas)])
        rng = np.random.default_rng(3)
        trace = []
        for _ in range(50):
            actions = rng.uniform(-1, 1, (n_arenas, 3))
            trace.append(core.step(actions).rewards[0].copy())
        return np.array(trace), core.target_pos[0].copy()

    a, b = run(1), run(1)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    core1, core4 = RoundupCore(CFG, 1), RoundupCore(CFG, 4)
    core1.reset_arenas([0], seeds=[11])
    core4.reset_arenas(range(4), seeds=[11, 12, 13, 14])
    assert np.array_equal(core1.observations()[0], core4.observations()[0])
    assert not np.array_equal(core4.observations()[0], core4.observations()[1])


def test_reset_options_are_validated():
    core = RoundupCore(CFG, 1)
    with pytest.raises(ValueError, match="uav_positions"):
        core.reset_arenas([0], options=[{"uav_positions": [[0, 0]]}])
    with pytest.raises(ValueError, match="outside the arena"):
        core.reset_arenas([0], options=[{"target_positions": [[3000.0, 10.0]]}])
    with pytest.raises(ValueError, match="NaN"):
        core.reset_arenas([0], options=[{"uav_headings": [0.0, np.nan, 0.0]}])
    with pytest.warns(UserWarning, match="unknown reset option"):
        core.reset_arenas([0], options=[{"uav_position": [[0, 0]]}])


def test_layout_splits_without_magic_numbers():
    lay = ObservationLayout.build(4, 2, 1)
    obs = np.arange(lay.size, dtype=float)
    parts = lay.split(obs)
    assert parts["targets"].shape == (2, 7) and parts["teammates"].shape == (3, 5) and parts["obstacles"].shape == (1, 4)
    assert lay.size == 4 + 4 + 2 * 7 + 3 * 5 + 4
    assert np.array_equal(np.concatenate([p.reshape(-1) for p in parts.values()]), obs)


@pytest.mark.parametrize("n_targets", [2, 11])  # the caught-flag tuples come from a table up to 10 targets
def test_caught_flags_in_infos(n_targets):
    cfg = make_config("roundup-3v1", n_targets=n_targets, n_uavs=3, arena_size=6000.0, max_steps=3)
    core = RoundupCore(cfg, 2)
    core.reset_arenas([0, 1], seeds=[0, 1])
    core.caught[1, 1] = True
    infos = core.slot_infos(core.step(np.zeros((2, 3))))
    assert len(infos) == 6
    assert infos[0]["targets_caught"] == (False,) * n_targets
    assert infos[4]["targets_caught"] == tuple(j == 1 for j in range(n_targets))


def test_a_target_cannot_fly_through_a_uav():
    from sb3_roundup.env.target import step_targets

    cfg = CFG.replace(target_wander_turn=0.0, perception_range=10.0)
    start = np.array([[[1000.0, 1000.0]]])
    # The UAV sits 300 m straight ahead and the target perceives nothing beyond 10 m: it wanders on at
    # 25 m a step and would pass through the UAV's body (60 m contact) without the block.
    uav = np.array([[[1300.0, 1000.0], [200.0, 200.0], [200.0, 400.0]]])
    position, heading = start, np.zeros((1, 1))
    for _ in range(20):
        position, heading, _ = step_targets(
            position, heading, uav, np.zeros((1, 0, 2)), np.zeros((1, 1), bool), np.zeros((1, 1)), cfg
        )
        assert np.linalg.norm(position[0, 0] - uav[0, 0]) >= cfg.uav_radius + cfg.target_radius - 1e-6
    assert position[0, 0, 0] == pytest.approx(1300.0 - cfg.uav_radius - cfg.target_radius)  # stopped at contact
