"""What a Ray task does on its node, without a cluster: a training stops at its driver's cancel file
as after a Ctrl-C, its run saved and resumable, and records its driver's command line (the cluster
itself: tests/test_ray_cluster.py)."""

import numpy as np
import pytest
import yaml
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from sb3_roundup.zoo import ray_tasks
from sb3_roundup.zoo.ray_tasks import ProgressCallback, Reporter, cancel_path, cancelled
from sb3_roundup.zoo.train import TrainArgs, TrainingInterrupted, recording_command, resume, train


class Board:
    """A stand-in for the progress board actor: it takes every report and keeps the last progress."""

    def __init__(self):
        self.last = {}
        board = self

        class Method:
            def __init__(self, name):
                self.name = name

            def remote(self, *args, **fields):
                if self.name == "progress":
                    board.last = fields

        self.started, self.progress = Method("started"), Method("progress")


class CancelAt(BaseCallback):
    """The driver's Ctrl-C, as the task sees it: the cancel file appears once the run passes ``steps``."""

    def __init__(self, path, steps):
        super().__init__()
        self.path, self.steps = path, steps

    def _on_step(self):
        if self.num_timesteps >= self.steps:
            self.path.touch()
        return True


def test_a_training_stops_at_its_drivers_cancel_file_and_resumes_to_one_curve(tmp_path, monkeypatch):
    monkeypatch.setattr(ray_tasks, "REPORT_EVERY", 0.0)  # (look after every rollout)
    settings = {"log_folder": str(tmp_path), "driver": "d1"}
    assert not cancelled(settings)
    args = TrainArgs(
        "maddpg",
        "roundup-3v1",
        n_timesteps=1200,
        log_folder=str(tmp_path),
        hyperparams={"n_envs": 2, "learning_starts": 200, "batch_size": 32, "buffer_size": 20000},
        env_kwargs={"max_steps": 20},
        eval_freq=240,
        eval_episodes=2,
        n_eval_envs=2,
        save_freq=240,
        verbose=0,
    )
    cancel = cancel_path(tmp_path, "d1")
    cancel.parent.mkdir()
    board = Board()
    callback = ProgressCallback(Reporter(board, "train k"), lambda: cancelled(settings))
    driver = "sb3-roundup compare maddpg --env roundup-3v1 --seeds 1 -f logs --ray auto"
    with pytest.raises(TrainingInterrupted) as stopped, recording_command(driver):  # as a task runs them
        train(args, callback=CallbackList([CancelAt(cancel, 500), callback]))
    (folder,) = (tmp_path / "maddpg").iterdir()
    latest = yaml.safe_load((folder / "checkpoints" / "latest.yml").read_text())
    at = stopped.value.steps
    assert 500 <= at < 1200 and latest == {
        "model": f"rl_model_{at}_steps_interrupted.zip",
        "replay_buffer": f"rl_model_replay_buffer_{at}_steps_interrupted.npz",
        "timesteps": at,
    }
    cancel.unlink()  # (the driver's next compare has a new cancel file)
    with recording_command(driver):
        resume(folder)
    assert (folder / "command.txt").read_text().splitlines() == [driver, driver]  # not Ray's worker's argv
    first, second = yaml.safe_load((folder / "roundup-3v1" / "sessions.yml").read_text())
    assert (first["steps_to"], second["steps_from"], second["steps_to"]) == (at, at, 1200)
    with np.load(folder / "evaluations.npz") as evaluations:
        assert list(evaluations["timesteps"]) == list(range(240, 1201, 240))  # one curve, no seam
        assert evaluations["caught"].shape == evaluations["successes"].shape == (5, 2)
