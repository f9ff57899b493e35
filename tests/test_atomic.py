"""One atomic writer for every file the package writes: whole files only, and the umask's permissions."""

import os
import stat

import pytest

from sb3_roundup import GCMSA, make_vec_env
from sb3_roundup.atomic import atomic_file, atomic_path
from sb3_roundup.env.render import save_trajectory_plot
from sb3_roundup.evaluation import random_policy, record_episode


@pytest.fixture
def umask_027():
    previous = os.umask(0o027)
    yield 0o640
    os.umask(previous)


def mode(path):
    return stat.S_IMODE(path.stat().st_mode)


def test_an_error_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "model.zip"
    target.write_bytes(b"good")
    with pytest.raises(RuntimeError), atomic_file(target) as file:
        file.write(b"half")
        raise RuntimeError("interrupted")
    assert target.read_bytes() == b"good"
    assert [p.name for p in tmp_path.iterdir()] == ["model.zip"]


def test_suffix_is_added_and_parents_created(tmp_path):
    with atomic_file(tmp_path / "a" / "b" / "ckpt", "zip") as file:
        file.write(b"x")
    assert (tmp_path / "a" / "b" / "ckpt.zip").read_bytes() == b"x"
    with pytest.raises(ValueError, match="mode='a'"), atomic_file(tmp_path / "c.txt", mode="a"):
        pass


def test_files_get_the_umask_permissions_not_mkstemps_0600(tmp_path, umask_027):
    with atomic_path(tmp_path / "plain.txt") as tmp:
        tmp.write_text("x")
    model = GCMSA("MlpPolicy", make_vec_env("roundup-3v1", n_envs=1, max_steps=20), seed=0, learning_starts=10)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    episode = record_episode("roundup-3v1", random_policy(0), seed=0, max_steps=5)
    save_trajectory_plot(tmp_path / "plot.png", episode.config, episode.obstacle_pos, episode.trail)
    for name in ("plain.txt", "model.zip", "buffer.pkl", "plot.png"):
        assert mode(tmp_path / name) == umask_027, name
