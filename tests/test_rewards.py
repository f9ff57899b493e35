"""The shaped reward (rewards.py): hand-built formations, bounds, monotonicity in catches and
detections, and what scripted episodes earn around a catch."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_roundup.env.config import make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.rewards import compute_rewards, focus_targets
from sb3_roundup.env.scripted import ScriptedController

CFG = make_config("roundup-3v1")
RING = 200.0  # UAVs inside the capture distance (250 m)


def shaping(cfg, uavs, targets, active=None):
    """Unweighted (distance, angle) terms ``(N,)`` of one arena."""
    uavs, targets = np.asarray(uavs, float)[None], np.asarray(targets, float)[None]
    m = targets.shape[1]
    active = np.ones((1, m), bool) if active is None else np.asarray(active, bool)[None]
    _, terms = compute_rewards(
        uavs, targets, np.zeros((1, 0, 2)), active, np.zeros((1, m), bool), np.zeros(uavs.shape[:2], bool), cfg
    )
    return terms["distance"][0], terms["angle"][0]


def around(centre, degrees, radius=RING):
    rad = np.radians(degrees)
    return np.asarray(centre) + radius * np.stack([np.cos(rad), np.sin(rad)], axis=-1)


# Targets in the open, at the west edge and in the south-west corner; the formation the paper
# intends at each (psi* = 2 pi / 3, pi / 3, pi / 6), facing away from the walls.
PLACES = {"open": (1250.0, 1250.0), "edge": (240.0, 1250.0), "corner": (240.0, 240.0)}
FORMATIONS = {"open": [0, 120, 240], "edge": [-60, 0, 60], "corner": [15, 45, 75]}


@pytest.mark.parametrize("place", sorted(PLACES))
def test_each_place_has_its_own_formation_as_the_optimum(place):
    team = {f: shaping(CFG, around(PLACES[place], FORMATIONS[f]), [PLACES[place]])[1].sum() for f in FORMATIONS}
    assert team[place] == pytest.approx(0.0)  # the intended formation is perfect there...
    for other, score in team.items():
        if other != place:
            assert score < team[place] - 0.01, (place, team)  # ...and strictly better than the others


def test_a_wall_never_costs_angle_reward_compared_with_the_open():
    # Eq. 15 as printed: equal spacing scores better at an edge than the half-plane formation does.
    for place in ("edge", "corner"):
        best_here = shaping(CFG, around(PLACES[place], FORMATIONS[place]), [PLACES[place]])[1].sum()
        best_open = shaping(CFG, around(PLACES["open"], FORMATIONS["open"]), [PLACES["open"]])[1].sum()
        assert best_here == pytest.approx(best_open)


@pytest.mark.parametrize("place", sorted(PLACES))
def test_a_lone_uav_on_its_target_scores_the_bound(place):
    cfg = make_config("roundup-6v2")
    centre = np.asarray(PLACES[place])
    far_target = (3500.0, 3500.0)
    # UAV 0 alone near the first target; the others all focus on the second one.
    uavs = np.vstack([around(centre, [30]), around(far_target, [0, 60, 120, 180, 240])])
    distance, angle = shaping(cfg, uavs, [centre, far_target])
    # Mean over the two targets: the focus' -1 (no partner), the other target's -1 (not its focus).
    assert angle[0] == pytest.approx(-1.0)
    assert distance[0] == pytest.approx(-0.5)  # inside the capture ring (0) and the other target (-1)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    scenario=st.sampled_from(["roundup-3v1", "roundup-4v1", "roundup-6v2", "roundup-8v2"]),
)
def test_terms_are_bounded_and_catching_never_lowers_them(seed, scenario):
    """Catching a target never lowers anyone's distance term nor its catchers' angle term. (Others'
    angle terms may move: their group changes.)"""
    cfg = make_config(scenario)
    rng = np.random.default_rng(seed)
    n, m, L = cfg.n_uavs, cfg.n_targets, cfg.arena_size
    targets = rng.uniform(0, L, (m, 2))
    # Some UAVs crowd the targets, so that groups, lone UAVs and walls all come up.
    crowd = targets[rng.integers(m, size=n)] + rng.normal(0, 200, (n, 2))
    uavs = np.clip(np.where(rng.random((n, 1)) < 0.5, crowd, rng.uniform(0, L, (n, 2))), 0, L)
    active = rng.random(m) < 0.8
    distance, angle = shaping(cfg, uavs, targets, active)
    for term in (distance, angle):
        assert ((term >= -1.0 - 1e-12) & (term <= 0.0)).all()
    focus, reach = focus_targets(uavs[None], targets[None], active[None])
    for j in range(m):
        if active[j]:
            catchers = (focus[0] == j) & np.isfinite(reach[0])
            after = shaping(cfg, uavs, targets, active & (np.arange(m) != j))
            assert (after[0] >= distance - 1e-12).all()
            assert (after[1][catchers] >= angle[catchers] - 1e-12).all()


def test_the_shaping_pulls_towards_a_targets_true_position_detected_or_not():
    uavs = [[300.0, 300.0], [600.0, 300.0], [300.0, 600.0]]
    far, near = shaping(CFG, uavs, [[2000.0, 2000.0]]), shaping(CFG, uavs, [[700.0, 700.0]])
    assert (near[0] > far[0]).all()


@pytest.mark.parametrize("scenario", ["roundup-6v2", "roundup-8v2"])
def test_scripted_catchers_earn_no_less_shaping_after_the_first_catch(scenario):
    """The review's measurement: per-UAV shaping over the 10 steps before the first catch and after it
    (the old reward fell from -0.24 to -0.48 a step on roundup-6v2)."""
    cfg = make_config(scenario)
    arenas = 40
    core = RoundupCore(cfg, arenas)
    core.reset_arenas(range(arenas), seeds=list(range(arenas)))
    controller = ScriptedController(cfg)
    trace, first_catch, end = [], np.full(arenas, -1), np.full(arenas, cfg.max_steps)
    for step in range(cfg.max_steps):
        result = core.step(controller(core.observations()))
        trace.append(cfg.reward_distance * result.reward_terms["distance"] + cfg.reward_angle * result.reward_terms["angle"])
        first_catch = np.where((first_catch < 0) & result.newly_caught.any(axis=1), step, first_catch)
        end = np.where((end == cfg.max_steps) & (result.terminated | result.truncated), step, end)
    trace = np.stack(trace, axis=1)  # (B, T, N); an arena's steps after its end are ignored below
    windows = [
        (trace[k, t - 10 : t].mean(), trace[k, t + 1 : t + 11].mean())
        for k, t in enumerate(first_catch)
        if t >= 10 and t + 10 < end[k]
    ]
    assert len(windows) >= 10  # enough episodes catch one target and go on for 10 steps
    before, after = np.mean(windows, axis=0)
    assert after >= before, (before, after)


def test_discovery_pays_the_team_once_per_target_first_detected():
    # UAV 0 flies east towards target 0, just out of detection range; target 1 is far away.
    cfg = make_config("roundup-3v1", n_targets=2, reward_discovery=5.0)
    start = {
        "uav_positions": [[1000.0, 1000.0], [200.0, 200.0], [200.0, 2300.0]],
        "uav_headings": [0.0, 0.0, 0.0],
        "target_positions": [[1000.0 + cfg.detection_range + 10.0, 1000.0], [2300.0, 2300.0]],
        "target_headings": [np.pi, 0.0],
    }
    core = RoundupCore(cfg, 1)
    core.reset_arenas([0], seeds=[0], options=[start])
    assert not core.known.any()
    first = core.step(np.zeros((1, 3)))
    assert core.known[0].tolist() == [True, False]
    assert first.reward_terms["discovery"][0].tolist() == [1.0, 1.0, 1.0]  # the whole team, once
    second = core.step(np.zeros((1, 3)))
    assert second.reward_terms["discovery"][0].tolist() == [0.0, 0.0, 0.0]  # known stays known: no second pay

    paper = RoundupCore(make_config("roundup-3v1", n_targets=2), 1)
    paper.reset_arenas([0], seeds=[0], options=[start])
    plain = paper.step(np.zeros((1, 3)))
    np.testing.assert_allclose(first.rewards - plain.rewards, 5.0)  # the weight, on top of the paper's reward


def test_coverage_pays_the_team_for_ground_first_searched_while_a_target_is_unknown():
    # Four cells of 1250 m, centres at 625 and 1875 m on each axis. UAV 0 flies east and comes within
    # the detection range (500 m) of the cell centred at (1875, 625) on its first step; the others fly
    # west, away from every centre.
    cfg = make_config("roundup-3v1", reward_coverage=8.0, search_cell=1250.0)
    start = {
        "uav_positions": [[1340.0, 625.0], [200.0, 200.0], [200.0, 2300.0]],
        "uav_headings": [0.0, np.pi, np.pi],
        "target_positions": [[2300.0, 2300.0]],
        "target_headings": [0.0],
    }
    core = RoundupCore(cfg, 1)
    core.reset_arenas([0], seeds=[0], options=[start])
    assert not core.search.searched.any()  # nothing within reach at the start
    first = core.step(np.zeros((1, 3)))
    assert core.search.searched[0].tolist() == [[False, False], [True, False]]  # (x, y) cell (1875, 625)
    assert first.reward_terms["coverage"][0].tolist() == [0.25, 0.25, 0.25]  # a quarter of the arena, to all
    second = core.step(np.zeros((1, 3)))
    assert second.reward_terms["coverage"][0].tolist() == [0.0, 0.0, 0.0]  # searched stays searched

    plain = RoundupCore(make_config("roundup-3v1"), 1)  # the paper's reward keeps no record
    plain.reset_arenas([0], seeds=[0], options=[start])
    assert plain.search is None
    np.testing.assert_allclose(first.rewards - plain.step(np.zeros((1, 3))).rewards, 8.0 * 0.25)

    seen = {**start, "target_positions": [[1500.0, 900.0]]}  # UAV 0 sees the target from the start
    core.reset_arenas([0], seeds=[0], options=[seen])
    assert core.known.all() and not core.search.searched.any()
    assert core.step(np.zeros((1, 3))).reward_terms["coverage"][0].tolist() == [0.0, 0.0, 0.0]  # nothing left to find
    assert core.search.searched[0, 1, 0]  # the ground is still recorded
    with pytest.raises(ValueError, match=r"search_cell=0.0 is invalid: must be a finite number > 0"):
        make_config("roundup-3v1", search_cell=0.0)


def test_the_detection_band_pays_no_pull_inside_the_detection_range():
    target = [1250.0, 1250.0]
    capture = make_config("roundup-3v1")
    detection = make_config("roundup-3v1", distance_band="detection")
    inside = around(target, [0, 120, 240], radius=400.0)  # outside the capture distance, inside detection
    assert (shaping(capture, inside, [target])[0] < 0).all()  # the default pulls each UAV in to 250 m
    assert (shaping(detection, inside, [target])[0] == 0).all()
    edge = around(target, [0, 120, 240], radius=detection.detection_range)
    far = around(target, [0, 120, 240], radius=1000.0)
    assert (shaping(detection, edge, [target])[0] == 0).all()  # continuous at the detection range
    assert (shaping(detection, far, [target])[0] < 0).all()
    assert (shaping(detection, far, [target])[1] == shaping(capture, far, [target])[1]).all()  # angles untouched
    with pytest.raises(ValueError, match=r"distance_band='ring' is invalid: must be one of \['capture', 'detection'\]"):
        make_config("roundup-3v1", distance_band="ring")
