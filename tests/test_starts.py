"""Starting placements of the paper's three cases (``sb3_roundup.env.starts``): where edge and corner
starts put the targets, that the env takes them, and the ``evaluate --starts`` command."""

import json
import subprocess
import sys

import numpy as np
import pytest

from sb3_roundup.env.config import SCENARIOS, make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.starts import start_options, wall_band


def _wall_distances(config, point):
    """Distance of a point from the nearer wall on each axis."""
    return np.minimum(point, config.arena_size - point)


def test_wall_band_of_roundup_3v1_is_the_margin_plus_a_capture_distance():
    config = make_config("roundup-3v1")
    assert wall_band(config) == (130.0, 320.0)  # 100 m margin + 30 m radius; obstacles from 500 m minus 180
    assert wall_band(config.replace(capture_distance=100.0)) == (130.0, 230.0)


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_edge_starts_lie_near_exactly_one_wall_and_corner_starts_near_two(scenario):
    config = make_config(scenario)
    low, high = wall_band(config)
    for case, near_walls in (("edge", 1), ("corner", 2)):
        for options in start_options(config, case, 200, seed=1):
            targets = options["target_positions"]
            assert targets.shape == (config.n_targets, 2)
            for point in targets:
                gaps = _wall_distances(config, point)
                near = (gaps >= low) & (gaps <= high)
                assert near.sum() == near_walls, (case, point)
                assert (gaps >= low).all()  # never inside the wall margin
                if case == "edge":
                    assert gaps[~near][0] >= 0.2 * config.arena_size  # far from the corners
            if config.n_targets > 1:
                assert np.linalg.norm(targets[0] - targets[1]) >= 2 * config.target_radius


def test_all_four_walls_and_corners_are_drawn():
    config = make_config("roundup-3v1")
    edges, corners = set(), set()
    for options in start_options(config, "edge", 200, seed=0):
        x, y = options["target_positions"][0]
        edges.add(min((x, "W"), (config.arena_size - x, "E"), (y, "S"), (config.arena_size - y, "N"))[1])
    for options in start_options(config, "corner", 200, seed=0):
        x, y = options["target_positions"][0]
        corners.add((x > config.arena_size / 2, y > config.arena_size / 2))
    assert edges == {"W", "E", "S", "N"} and len(corners) == 4


def test_the_env_starts_its_episodes_from_the_placements_clear_of_obstacles():
    config = make_config("roundup-6v2")
    options = start_options(config, "corner", 20, seed=3)
    core = RoundupCore(config, 20)
    core.reset_arenas(range(20), seeds=list(range(20)), options=options)
    placed = np.stack([o["target_positions"] for o in options])
    assert np.array_equal(core.target_pos, placed)
    gaps = np.linalg.norm(core.target_pos[:, :, None] - core.obstacle_pos[:, None], axis=-1)
    assert (gaps > config.obstacle_radius + config.target_radius).all()


def test_anywhere_is_the_envs_own_draw_and_placements_follow_the_seed():
    config = make_config("roundup-3v1")
    assert start_options(config, "anywhere", 3) == [None, None, None]
    first, again = start_options(config, "edge", 5, seed=7), start_options(config, "edge", 5, seed=7)
    assert all(np.array_equal(a["target_positions"], b["target_positions"]) for a, b in zip(first, again, strict=True))


def test_unknown_case_and_a_too_small_arena_are_refused():
    config = make_config("roundup-3v1")
    with pytest.raises(ValueError, match=r"starting case 'middle' is unknown; allowed: \['anywhere', 'edge', 'corner'\]"):
        start_options(config, "middle", 1)
    with pytest.raises(ValueError, match="arena_size=1400.0 leaves no band"):
        wall_band(config.replace(arena_size=1400.0))


def test_evaluate_reports_each_starting_case():
    out = subprocess.run(
        [sys.executable, "-m", "sb3_roundup.cli", "evaluate", "scripted", "-n", "4", "--starts", "edge", "corner", "--json"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    results = json.loads(out)
    assert [r["starts"] for r in results] == ["edge", "corner"]
    assert all(r["episodes"] == 4 for r in results)
