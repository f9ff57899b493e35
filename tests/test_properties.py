"""Hypothesis properties over random configurations and actions."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sb3_roundup.env.config import RoundupConfig
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.spaces import observation_space


@st.composite
def configs(draw):
    n_uavs = draw(st.integers(3, 7))
    return RoundupConfig(
        n_uavs=n_uavs,
        n_targets=draw(st.integers(1, 3)),
        n_obstacles=draw(st.integers(0, 2)),
        arena_size=draw(st.floats(1500.0, 5000.0)),
        uav_speed=draw(st.floats(1.0, 8.0)),
        target_speed=draw(st.floats(8.0, 12.0)),
        max_turn_rate=draw(st.floats(0.01, 0.3)),
        min_encirclers=draw(st.integers(2, 3)),
        max_steps=30,
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cfg=configs(), seed=st.integers(0, 2**31 - 1), scale=st.floats(0.0, 5.0))
def test_state_stays_valid_under_any_actions(cfg, seed, scale):
    core = RoundupCore(cfg, 3)
    core.reset_arenas(range(3), seeds=[seed, seed + 1, seed + 2])
    rng = np.random.default_rng(seed)
    space = observation_space(core.layout)
    for _ in range(cfg.max_steps):
        result = core.step(rng.uniform(-scale, scale, (3, cfg.n_uavs)))  # out-of-range actions are clipped
        for pos in (core.uav_pos, core.target_pos):
            assert np.isfinite(pos).all()
            assert (pos >= 0).all() and (pos <= cfg.arena_size).all()
        for heading in (core.uav_heading, core.target_heading):
            assert (heading >= -np.pi).all() and (heading < np.pi).all()
        assert np.isfinite(result.rewards).all()
        obs = core.observations()
        assert np.isfinite(obs).all()
        assert all(space.contains(o) for o in obs.reshape(-1, core.layout.size))
        gaps = np.linalg.norm(core.uav_pos[:, :, None] - core.obstacle_pos[:, None], axis=-1)
        assert (gaps >= cfg.obstacle_radius + cfg.uav_radius - 1e-6).all()
