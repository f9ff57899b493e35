"""RoundupConfig validation and the scenario presets."""

import math

import pytest

from sb3_roundup.env.config import SCENARIOS, RoundupConfig, make_config


@pytest.mark.parametrize(
    "field, value",
    [
        ("arena_size", 0.0),
        ("arena_size", -5.0),
        ("uav_speed", 0.0),
        ("target_speed", -1.0),
        ("detection_range", float("nan")),
        ("n_uavs", 2),
        ("n_targets", 0),
        ("n_obstacles", -1),
        ("max_steps", 0),
        ("perception_range", 600.0),  # >= detection range: the target would always see first
        ("capture_distance", 700.0),  # beyond the detection range
        ("interception_radius", 300.0),  # beyond the capture distance
        ("target_wander_speed", 6.0),  # faster than the escape speed
        ("reward_success", -1.0),
        ("n_uavs", 2.5),
    ],
)
def test_invalid_values_name_the_field_and_value(field, value):
    with pytest.raises(ValueError, match=field) as err:
        RoundupConfig(**{field: value})
    assert repr(value) in str(err.value) or str(value) in str(err.value)


def test_fewer_uavs_than_min_encirclers_is_refused():
    with pytest.raises(ValueError, match="min_encirclers"):
        make_config("roundup-3v1", min_encirclers=4)


def test_unknown_keys_are_refused_with_the_allowed_list():
    with pytest.raises(ValueError, match="speeed"):
        make_config("roundup-3v1", speeed=3)
    with pytest.raises(ValueError, match="allowed"):
        make_config("roundup-3v1").replace(bogus=1)


def test_unknown_scenario_lists_the_presets():
    with pytest.raises(ValueError, match="roundup-3v1"):
        make_config("roundup-9v9")


def test_presets_follow_table_3():
    expected = {
        "roundup-3v1": (3, 1, 2500.0),
        "roundup-4v1": (4, 1, 2500.0),
        "roundup-6v2": (6, 2, 4000.0),
        "roundup-8v2": (8, 2, 4000.0),
    }
    for name, (uavs, targets, size) in expected.items():
        cfg = make_config(name)
        assert (cfg.n_uavs, cfg.n_targets, cfg.arena_size, cfg.n_obstacles, cfg.max_steps) == (uavs, targets, size, 1, 200)
    assert set(SCENARIOS) == set(expected)


def test_paper_ratios_are_kept():
    cfg = make_config()
    assert cfg.target_speed / cfg.uav_speed == pytest.approx(1.1)
    assert cfg.perception_range / cfg.detection_range == pytest.approx(0.5)


def test_overrides_and_default_interception_radius():
    cfg = make_config("roundup-4v1", max_steps=50, capture_distance=200.0)
    assert cfg.max_steps == 50 and cfg.n_uavs == 4
    assert cfg.rho == pytest.approx(200.0 * math.sin(math.pi / 3))
    assert make_config(cfg) is cfg
