"""The searched ground (env/search.py): what each UAV is shown of it, hand-built, and the policies
that read it (the own token), saved and loaded by the safe loader."""

import numpy as np
import pytest

from sb3_roundup import GCMSA, MAPPO, make_vec_env
from sb3_roundup.env.config import make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.observation import SEARCH_FIELDS, ObservationLayout
from sb3_roundup.zoo.safe_load import load_model_file

# Four cells of 1250 m: centres at 625 and 1875 m on each axis, in the order (625, 625), (625, 1875),
# (1875, 625), (1875, 1875). UAV 0 sits at the arena's centre, 884 m from every centre (out of reach).
CFG = make_config("roundup-3v1", observe_search=True, search_cell=1250.0)
START = {
    "uav_positions": [[1250.0, 1250.0], [200.0, 2300.0], [2300.0, 2300.0]],
    "target_positions": [[2300.0, 300.0]],
    "obstacle_positions": [[1250.0, 1800.0]],
}


def shown(core, uav=0):
    """UAV ``uav``'s search fields of arena 0, by name."""
    block = core.layout.search.take(core.observations())[0, uav, 0]
    return dict(zip(SEARCH_FIELDS, block.tolist(), strict=True))


def test_each_uav_sees_the_unsearched_share_of_its_sectors_and_the_nearest_unsearched_cell():
    core = RoundupCore(CFG, 1)
    core.reset_arenas([0], seeds=[0], options=[START])
    assert not core.search.searched.any()
    seen = shown(core)
    # One cell in each diagonal sector, none in the others; the nearest of four equals: the first.
    assert [seen[s] for s in ("north_east", "north_west", "south_west", "south_east")] == [1.0, 1.0, 1.0, 1.0]
    assert [seen[s] for s in ("east", "north", "west", "south")] == [0.0, 0.0, 0.0, 0.0]
    assert (seen["dx"], seen["dy"], seen["unsearched"]) == (-0.25, -0.25, 1.0)

    searched = {**START, "uav_positions": [[1250.0, 1250.0], [700.0, 700.0], [2300.0, 2300.0]]}  # UAV 1 over (625, 625)
    core.reset_arenas([0], seeds=[0], options=[searched])
    assert core.search.searched[0].tolist() == [[True, False], [False, False]]
    seen = shown(core)
    assert seen["south_west"] == 0.0 and seen["north_east"] == seen["north_west"] == seen["south_east"] == 1.0
    assert (seen["dx"], seen["dy"], seen["unsearched"]) == (-0.25, 0.25, 0.75)  # the next cell, (625, 1875)
    assert shown(core, uav=2)["unsearched"] == 0.75  # the record is the team's


def test_the_layout_has_the_block_only_when_observed():
    plain = ObservationLayout.of(make_config("roundup-3v1"))
    layout = ObservationLayout.of(CFG)
    assert plain.search is None and layout.search.start == plain.size
    assert layout.size == plain.size + len(SEARCH_FIELDS)
    assert "searched ground" in layout.describe() and "searched" not in plain.describe()
    with pytest.raises(ValueError, match=r"observe_search='yes' is invalid: must be true or false"):
        make_config("roundup-3v1", observe_search="yes")


@pytest.mark.parametrize("cls", [GCMSA, MAPPO])
def test_policies_read_the_searched_ground_and_load_safely(cls, tmp_path):
    env = make_vec_env("roundup-3v1", n_envs=2, seed=0, max_steps=20, observe_search=True, search_cell=1250.0)
    settings = dict(n_steps=8, batch_size=8, n_epochs=1) if cls is MAPPO else dict(learning_starts=50, batch_size=16)
    model = cls("MlpPolicy", env, seed=0, **settings)
    model.learn(120)
    obs = env.reset()
    moved = obs.copy()
    block = model.obs_layout.search
    moved[:, block.start : block.stop] = 0.5  # only the searched ground differs
    actions = model.predict(obs, deterministic=True)[0]
    assert not np.allclose(model.predict(moved, deterministic=True)[0], actions)
    model.save(tmp_path / "model.zip")
    loaded = load_model_file(cls, tmp_path / "model.zip", env=env)
    assert loaded.obs_layout == model.obs_layout
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], actions)
    with pytest.raises(ValueError, match=r"search 1x11 \(40 values\).*\(29 values\)|Observation spaces do not match"):
        load_model_file(cls, tmp_path / "model.zip", env=make_vec_env("roundup-3v1", n_envs=2))
