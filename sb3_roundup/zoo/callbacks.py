"""The zoo's training callbacks: evaluation on validation episodes, and checkpoints a killed run resumes from.

Both count agent-steps (``model.num_timesteps``), as every step count of the package does.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

from sb3_roundup.algorithms.buffer_file import save_buffer
from sb3_roundup.atomic import atomic_file
from sb3_roundup.env.config import make_config
from sb3_roundup.env.views import ReductionView
from sb3_roundup.evaluation import EpisodeStats, run_episodes
from sb3_roundup.protocol import VALIDATION_SEED
from sb3_roundup.zoo.models import play_policy

#: Evaluation episode k of a training run is seeded with EVAL_SEED + k: the first validation episodes
#: (``sb3_roundup.protocol``), never a training arena's seed (arena k trains from seed + k).
EVAL_SEED = VALIDATION_SEED
#: The file in a run's checkpoint folder that names the newest complete checkpoint. It is written
#: last, after the model and the replay buffer, so it never points at a half-written checkpoint.
LATEST = "latest.yml"


class Evaluations:
    """The run's ``evaluations.npz``: per evaluation, the step count and every episode's success, team
    reward, length and targets rounded up (and the success rate, for a quick look). Files written
    before ``caught`` was kept read it as NaN."""

    KEYS = ("timesteps", "successes", "team_rewards", "lengths", "caught")

    def __init__(self, path: Path) -> None:
        self.path = path
        self.rows: list[tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        if path.exists():
            with np.load(path) as data:
                successes = data["successes"]
                caught = data["caught"] if "caught" in data.files else np.full(successes.shape, np.nan)
                self.rows = [
                    (int(t), successes[i], data["team_rewards"][i], data["lengths"][i], caught[i])
                    for i, t in enumerate(data["timesteps"])
                ]

    def add(self, timesteps: int, stats: EpisodeStats) -> None:
        self.rows.append((timesteps, stats.success, stats.team_reward, stats.length, stats.caught))
        self.save()

    def truncate(self, timesteps: int) -> None:
        """Forget evaluations made after ``timesteps`` (those of a segment lost to a kill)."""
        self.rows = [row for row in self.rows if row[0] <= timesteps]
        self.save()

    def save(self) -> None:
        arrays = {key: np.array([row[i] for row in self.rows]) for i, key in enumerate(self.KEYS)}
        arrays["success_rate"] = arrays["successes"].mean(axis=-1) if self.rows else np.zeros(0)
        with atomic_file(self.path) as file:
            np.savez(file, **arrays)


class RoundupEvalCallback(BaseCallback):
    """Every ``eval_freq`` agent-steps, play ``n_episodes`` validation episodes with the deterministic policy
    (through ``view``, the run's observation view, if any),
    log ``eval/success_rate``, ``eval/team_reward`` (the paper's, summed over the UAVs),
    ``eval/length`` and ``eval/targets_caught`` (mean targets rounded up per episode), append each
    episode's success, team reward, length and targets caught to ``evaluations.npz`` and keep
    ``best_model.zip`` by success rate.

    :param env_id: the scenario; ``env_kwargs`` its RoundupConfig overrides.
    :param run_folder: where ``evaluations.npz``, ``best_model.zip`` and ``best.yml`` go.
    :param n_eval_envs: arenas stepped at once while evaluating (episodes are played in batches of it).
    """

    def __init__(
        self,
        env_id: str,
        env_kwargs: dict[str, Any],
        run_folder: Path,
        eval_freq: int,
        n_episodes: int,
        n_eval_envs: int,
        verbose: int = 1,
        view: ReductionView | None = None,
    ) -> None:
        super().__init__(verbose)
        self.env_id, self.env_kwargs, self.view = env_id, env_kwargs, view
        self.config = make_config(env_id, **env_kwargs)
        self.n_targets = self.config.n_targets
        self.run_folder = run_folder
        self.eval_freq, self.n_episodes, self.n_eval_envs = eval_freq, n_episodes, max(1, n_eval_envs)
        self.evaluations = Evaluations(run_folder / "evaluations.npz")
        best = run_folder / "best.yml"
        self.best_success = yaml.safe_load(best.read_text())["success_rate"] if best.exists() else -1.0
        self.last_eval = self.evaluations.rows[-1][0] if self.evaluations.rows else 0
        self.resumed = False  # set for a resumed session (``train.resume``)

    def _on_training_start(self) -> None:
        """A resumed session makes at once an evaluation that was due at the step it resumes from: one its
        stopped session was making (a Ctrl-C during an evaluation saves the checkpoint at that step), so
        that the evaluations keep their spacing rather than come one VecEnv step late."""
        if self.resumed and self.eval_freq > 0 and self.num_timesteps - self.last_eval >= self.eval_freq:
            self.evaluate()

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.num_timesteps - self.last_eval >= self.eval_freq:
            self.evaluate()
        return True

    def evaluate(self) -> EpisodeStats:
        self.last_eval = self.num_timesteps
        policy = play_policy(self.model, self.config, self.view)
        batches = []
        for start in range(0, self.n_episodes, self.n_eval_envs):
            count = min(self.n_eval_envs, self.n_episodes - start)
            batches.append(run_episodes(self.config, policy, count, seed=EVAL_SEED + start))
        stats = EpisodeStats(
            *(np.concatenate([getattr(b, f.name) for b in batches]) for f in dataclasses.fields(EpisodeStats))
        )
        self.evaluations.add(self.num_timesteps, stats)
        self.logger.record("eval/success_rate", stats.success_rate)
        self.logger.record("eval/team_reward", float(stats.team_reward.mean()))
        self.logger.record("eval/length", float(stats.length.mean()))
        self.logger.record("eval/targets_caught", float(stats.caught.mean()))
        if self.verbose:
            caught = f", targets caught {stats.caught.mean():.2f} of {self.n_targets}" if self.n_targets > 1 else ""
            print(
                f"eval at {self.num_timesteps:,} agent-steps: success {stats.success_rate:.2f}{caught}, "
                f"team reward {stats.team_reward.mean():.1f} ({self.n_episodes} episodes)",
                flush=True,
            )
        if stats.success_rate > self.best_success:
            self.best_success = stats.success_rate
            save_model(self.model, self.run_folder / "best_model.zip")
            with atomic_file(self.run_folder / "best.yml", mode="w") as file:
                yaml.safe_dump({"success_rate": float(stats.success_rate), "timesteps": int(self.num_timesteps)}, file)
        return stats


class ResumableCheckpoint(BaseCallback):
    """Every ``save_freq`` agent-steps, save the model and (with ``save_replay_buffer``) its replay buffer
    into ``checkpoints/``, then name them in ``latest.yml``.

    Each file is written atomically and ``latest.yml`` last, so a run killed at any moment leaves a
    complete checkpoint that ``latest.yml`` names. Every model checkpoint is kept; only the newest
    replay buffer is (they are large). ``on_save(steps)``, if given, runs once a checkpoint's files
    are written, just before ``latest.yml`` names them: what it records is then never behind the
    checkpoint a killed run resumes from (at most one checkpoint ahead, if killed in between).

    The periodic checkpoints stay on their grid (the first rollout end at or past each multiple of
    ``save_freq``) across an interrupted session, so a resumed run keeps the checkpoints an
    uninterrupted one would; the checkpoint of the interruption itself (``save(interrupted=True)``)
    is named ``rl_model_<steps>_steps_interrupted.zip``, which resumes the run but is not one of
    the periodic ones that ``--load-checkpoint`` lists and :mod:`sb3_roundup.zoo.averaging` averages.
    """

    def __init__(
        self,
        folder: Path,
        save_freq: int,
        save_replay_buffer: bool,
        verbose: int = 0,
        on_save: Callable[[int], None] | None = None,
    ) -> None:
        super().__init__(verbose)
        self.folder, self.save_freq, self.save_replay_buffer = folder, save_freq, save_replay_buffer
        self.on_save = on_save
        latest = read_latest(folder)
        self.last_save = latest["timesteps"] if latest else 0

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        # At the end of a rollout, not on a step: SB3 stores a step's transition after the step's
        # callbacks, so a buffer saved there would lack it and a resumed run would lose it.
        if self.save_freq > 0 and self.num_timesteps // self.save_freq > self.last_save // self.save_freq:
            self.save()

    def save(self, interrupted: bool = False) -> dict[str, Any]:
        """Write a checkpoint at the current step and return what ``latest.yml`` now says;
        ``interrupted``: the checkpoint of a session stopped between two periodic ones."""
        # The model's count, not the callback's copy: after a Ctrl-C between a step and its callbacks
        # the copy lags, and the checkpoint would be named for a step the model has gone past.
        self.last_save = steps = self.model.num_timesteps
        previous = read_latest(self.folder)
        name = f"{steps}_steps_interrupted" if interrupted else f"{steps}_steps"
        entry: dict[str, Any] = {"timesteps": int(steps), "model": f"rl_model_{name}.zip", "replay_buffer": None}
        save_model(self.model, self.folder / entry["model"])
        if self.save_replay_buffer and hasattr(self.model, "replay_buffer"):
            entry["replay_buffer"] = f"rl_model_replay_buffer_{name}.npz"
            save_replay_buffer(self.model, self.folder / entry["replay_buffer"])
        if self.on_save is not None:
            self.on_save(int(steps))
        with atomic_file(self.folder / LATEST, mode="w") as file:
            yaml.safe_dump(entry, file)
        if previous and previous.get("replay_buffer") and previous["replay_buffer"] != entry["replay_buffer"]:
            (self.folder / previous["replay_buffer"]).unlink(missing_ok=True)
        if self.verbose:
            print(f"checkpoint at {steps:,} agent-steps in {self.folder}", flush=True)
        return entry


def save_model(model: BaseAlgorithm, path: Path) -> None:
    """``model.save(path)``, atomically for every algorithm (SB3's own ``save`` writes in place)."""
    with atomic_file(path, "zip") as file:
        model.save(file)


def save_replay_buffer(model: BaseAlgorithm, path: Path) -> None:
    """The model's replay buffer as arrays (``.npz``, :mod:`sb3_roundup.algorithms.buffer_file`: no pickle),
    atomically, for every off-policy algorithm."""
    save_buffer(model.replay_buffer, path)


def read_latest(folder: Path) -> dict[str, Any] | None:
    """What ``latest.yml`` says (``None`` if there is no checkpoint yet)."""
    path = folder / LATEST
    return yaml.safe_load(path.read_text()) if path.exists() else None
