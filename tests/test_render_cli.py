"""Pictures and the command line."""

import imageio.v2 as imageio
import numpy as np
import pytest

from sb3_roundup.cli import main
from sb3_roundup.env.config import make_config
from sb3_roundup.env.render import frame, save_animation, save_trajectory_plot
from sb3_roundup.env.scripted import ScriptedController
from sb3_roundup.evaluation import record_episode


@pytest.fixture(scope="module")
def episode():
    cfg = make_config("roundup-3v1", max_steps=30)
    return record_episode(cfg, ScriptedController(cfg), seed=0)


def test_frame_draws_the_bodies(episode):
    image = frame(episode.config, episode.obstacle_pos, episode.trail, size_px=300)
    assert image.shape == (300, 300, 3) and image.dtype == np.uint8
    red = (image[..., 0] > 180) & (image[..., 1] < 80) & (image[..., 2] < 80)
    blue = (image[..., 2] > 150) & (image[..., 0] < 80)
    black = image.sum(axis=-1) < 30
    assert red.any() and blue.any() and black.any()  # target, UAVs, obstacle


def test_png_and_gif_are_written(tmp_path, episode):
    png = save_trajectory_plot(tmp_path / "plot.png", episode.config, episode.obstacle_pos, episode.trail)
    assert imageio.imread(png).shape[-1] in (3, 4)
    gif = save_animation(tmp_path / "anim.gif", episode.config, episode.obstacle_pos, episode.trail, every=10)
    frames = imageio.mimread(gif)
    assert len(frames) >= 4
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary left behind


def test_cli_list(capsys):
    main(["list"])
    out = capsys.readouterr().out
    for name in ("roundup-3v1", "roundup-4v1", "roundup-6v2", "roundup-8v2"):
        assert name in out
    main(["list", "-v"])
    assert "capture_distance" in capsys.readouterr().out


def test_cli_enjoy_writes_files_and_refuses_to_overwrite(tmp_path, capsys):
    png, gif = tmp_path / "out.png", tmp_path / "out.gif"
    main(
        [
            "enjoy",
            "scripted",
            "--env",
            "roundup-3v1",
            "--png",
            str(png),
            "--gif",
            str(gif),
            "--every",
            "20",
            "--env-kwargs",
            '{"max_steps": 40}',
        ]
    )
    out = capsys.readouterr().out
    assert "team episode reward" in out and png.exists() and gif.exists()
    before = png.read_bytes()
    with pytest.raises(SystemExit) as exit_info:
        main(["enjoy", "random", "--png", str(png)])
    assert exit_info.value.code == 2 and "already exists; pass --overwrite" in capsys.readouterr().err
    assert png.read_bytes() == before


def test_cli_evaluate_and_bad_input(capsys):
    main(["evaluate", "random", "--env", "roundup-3v1", "-n", "4", "--env-kwargs", '{"max_steps": 10}'])
    assert "success 0.00" in capsys.readouterr().out
    main(["evaluate", "scripted", "--env", "roundup-3v1", "roundup-6v2", "-n", "3", "--env-kwargs", '{"max_steps": 20}'])
    out = capsys.readouterr().out
    assert "scripted roundup-3v1" in out and "scripted roundup-6v2" in out
    with pytest.raises(SystemExit):
        main(["enjoy", "scripted", "--env-kwargs", '{"uav_speed": -1}'])
    assert "uav_speed" in capsys.readouterr().err
