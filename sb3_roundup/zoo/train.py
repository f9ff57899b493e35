"""Training runs in rl-baselines3-zoo run folders, that a Ctrl-C or a kill never loses.

A run folder ``<log_folder>/<algo>/<env>_<N>/`` (N the next free number; an earlier run is never
touched) holds::

    <env>.zip                 the final model (also written on Ctrl-C)
    best_model.zip, best.yml  the model with the best evaluation success rate so far, and its score
    evaluations.npz           every evaluation: timesteps, per-episode successes, team rewards, lengths
    <k>.monitor.csv.gz        SB3's monitor log, one file per session (a resumed run adds one)
    <k>.progress.csv.gz       SB3's logged metrics (train/..., rollout/..., eval/...), one file per session
                              (both written as .csv while the session runs, and gzipped when it ends)
    checkpoints/              rl_model_<steps>_steps.zip every --save-freq, the newest replay buffer,
                              latest.yml (and rl_model_<steps>_steps_interrupted.zip where a session stopped)
    <env>/config.yml          the hyperparameters as read (rl-zoo's name)
    <env>/args.yml            the arguments of the run, which ``--resume`` reads back
    <env>/key.yml             the run's key and the configuration it hashes (``sb3_roundup.zoo.runs``)
    <env>/sessions.yml        per session (start, each resume): steps trained, wall time, machine
    command.txt               the command line that started the run (and each resume)

``resume(run_folder)`` continues a run in place from the checkpoint ``checkpoints/latest.yml`` names:
step count, replay buffer, evaluations (those made after that checkpoint are dropped and redone)
and checkpoints carry on, so the learning curve has no seam.
"""

from __future__ import annotations

import dataclasses
import gzip
import os
import platform
import shlex
import shutil
import signal
import sys
import threading
import time
import uuid as uuid_module
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch as th
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from sb3_roundup.atomic import atomic_file
from sb3_roundup.env.vec_env import make_vec_env
from sb3_roundup.env.views import ViewedVecEnv
from sb3_roundup.zoo.algos import algo_class
from sb3_roundup.zoo.callbacks import ResumableCheckpoint, RoundupEvalCallback, read_latest, save_model
from sb3_roundup.zoo.hyperparams import Experiment, build_experiment
from sb3_roundup.zoo.models import load_saved
from sb3_roundup.zoo.runs import read_sessions, resolved_config, run_folders, run_start, start_reference, write_key
from sb3_roundup.zoo.training_log import TrainingLogCallback
from sb3_roundup.zoo.transfer import transfer_actor


@dataclass
class TrainArgs:
    """Everything a run is started with (saved as ``<env>/args.yml``); see ``sb3-roundup train --help``."""

    algo: str
    env: str
    n_timesteps: int | None = None
    seed: int = 0
    log_folder: str = "logs"
    hyperparams: dict[str, Any] = field(default_factory=dict)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    hyperparams_folder: str | None = None
    eval_freq: int = 25_000
    eval_episodes: int = 50
    n_eval_envs: int = 50
    save_freq: int = 50_000
    save_replay_buffer: bool = True
    trained_agent: str | None = None
    init_actor: str | None = None
    tensorboard_log: str | None = None
    progress: bool = False
    device: str = "cpu"
    torch_threads: int = 1
    verbose: int = 1
    uuid: bool = False

    def __post_init__(self) -> None:
        least = {"eval_freq": 0, "save_freq": 0, "eval_episodes": 1, "n_eval_envs": 1, "torch_threads": 1}
        for name, low in least.items():
            value = getattr(self, name)
            if not isinstance(value, int) or value < low:
                raise ValueError(f"--{name.replace('_', '-')}={value!r} is invalid: must be an integer >= {low}")
        if self.n_timesteps is not None and self.n_timesteps < (0 if self.init_actor else 1):
            raise ValueError(
                f"--n-timesteps={self.n_timesteps} is invalid: must be >= 1, or 0 with --init-actor "
                "(a zero-shot run: the transferred actor saved and evaluated on the preset, nothing trained)"
            )
        if self.init_actor and self.trained_agent:
            raise ValueError("--init-actor and --trained-agent exclude each other: the trained agent brings its own actor")


def run_folder_for(log_folder: str | Path, algo: str, env_id: str, uuid: bool = False) -> Path:
    """Create and return ``<log_folder>/<algo>/<env>_<N>`` with N the next free number (or a uuid suffix)."""
    parent = Path(log_folder) / algo
    parent.mkdir(parents=True, exist_ok=True)
    if uuid:
        folder = parent / f"{env_id}_{uuid_module.uuid4().hex[:12]}"
        folder.mkdir()
        return folder
    number = max(run_folders(log_folder, algo, env_id), default=0) + 1
    while True:  # mkdir without exist_ok: two runs started at once never share a folder
        try:
            folder = parent / f"{env_id}_{number}"
            folder.mkdir()
            return folder
        except FileExistsError:
            number += 1


def make_training_env(experiment: Experiment, seed: int, monitor_file: Path) -> VecEnv:
    """The vectorised env (``n_envs`` arenas, arena k seeded with seed + k) with a monitor log, its
    observations shown through the block's ``view`` if it has one."""
    env = make_vec_env(experiment.env_id, n_envs=experiment.n_envs, seed=seed, **experiment.env_kwargs)
    env = VecMonitor(env, filename=str(monitor_file), info_keywords=("is_success",))
    return env if experiment.view is None else ViewedVecEnv(env, experiment.view)


def _write_yaml(path: Path, data: Any) -> None:
    with atomic_file(path, mode="w") as file:
        yaml.safe_dump(data, file, sort_keys=False)


def _append_command(folder: Path) -> None:
    path = folder / "command.txt"
    previous = path.read_text() if path.exists() else ""
    with atomic_file(path, mode="w") as file:
        file.write(previous + shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]]) + "\n")


def _next_session(folder: Path) -> int:
    """k of this session's ``<k>.monitor.csv`` and ``<k>.progress.csv``: 0 for a new run, then 1, 2, ..."""
    return len(list(folder.glob("*.monitor.csv"))) + len(list(folder.glob("*.monitor.csv.gz")))


def compress_logs(folder: Path) -> None:
    """Gzip the run's ended sessions' ``<k>.monitor.csv`` and ``<k>.progress.csv`` (each ``.csv.gz``
    written atomically before the ``.csv`` goes): the logs are a run's largest text by far."""
    for path in [*folder.glob("*.monitor.csv"), *folder.glob("*.progress.csv")]:
        with atomic_file(path.with_name(path.name + ".gz")) as file:
            file.write(gzip.compress(path.read_bytes(), mtime=0))
        path.unlink()


def run_key_config(args: TrainArgs, experiment: Experiment) -> dict[str, Any]:
    """The resolved configuration of a run started with ``args`` (its key's, ``sb3_roundup.zoo.runs``)."""
    log_folder = Path(args.log_folder)
    start = start_reference("init_actor", args.init_actor, args.log_folder, log_folder) or start_reference(
        "trained_agent", args.trained_agent, args.log_folder, log_folder
    )
    return resolved_config(args.algo, args.env, args.seed, experiment.n_timesteps, experiment.hyperparams, start)


def train(args: TrainArgs) -> Path:
    """Start a new run; returns its folder. Ctrl-C saves the model and replay buffer and returns cleanly."""
    experiment = build_experiment(args.algo, args.env, args.hyperparams, args.env_kwargs, args.hyperparams_folder)
    if args.n_timesteps is not None:
        experiment.n_timesteps = args.n_timesteps
    key_config = run_key_config(args, experiment)  # (before the folder: a missing --init-actor fails first)
    folder = run_folder_for(args.log_folder, args.algo, args.env, args.uuid)
    _write_yaml(folder / args.env / "config.yml", experiment.hyperparams)
    _write_yaml(folder / args.env / "args.yml", {**dataclasses.asdict(args), "n_timesteps": experiment.n_timesteps})
    write_key(folder, args.env, key_config)
    _append_command(folder)
    th.set_num_threads(args.torch_threads)
    session = _next_session(folder)
    env = make_training_env(experiment, args.seed, folder / str(session))
    try:
        model = _new_model(args, experiment, env)
    except Exception:
        env.close()
        shutil.rmtree(folder)  # nothing was trained: leave no empty run folder behind
        raise
    print(f"training {args.algo} on {args.env} for {experiment.n_timesteps:,} agent-steps; run folder {folder}")
    _learn(model, experiment, args, folder, session, remaining=experiment.n_timesteps, reset=not args.trained_agent)
    return folder


def _new_model(args: TrainArgs, experiment: Experiment, env: VecEnv) -> BaseAlgorithm:
    """The model a new run starts from: fresh, a saved one (``--trained-agent``), or fresh with a
    saved actor (``--init-actor``)."""
    cls = algo_class(args.algo)
    if args.trained_agent:
        model = load_model(cls, args.trained_agent, env, args.device, **_continued_overrides(args, experiment))
        with_buffer = ""
        if hasattr(model, "replay_buffer"):  # off-policy
            buffer = saved_replay_buffer(Path(args.trained_agent))
            if buffer is not None:
                model.load_replay_buffer(buffer)
                with_buffer = f", with its replay buffer {buffer}"
            else:
                # As a fresh run does, it collects learning_starts transitions before its first update,
                # rather than training at once on the first few (its step count is past learning_starts).
                model.learning_starts += model.num_timesteps
                with_buffer = f", with an empty replay buffer: updates start at {model.learning_starts:,} agent-steps"
        print(f"continuing from {args.trained_agent} ({model.num_timesteps:,} agent-steps){with_buffer}")
        return model
    model = cls(
        experiment.policy,
        env,
        seed=args.seed,
        device=args.device,
        verbose=args.verbose,
        tensorboard_log=args.tensorboard_log,
        **experiment.algo_kwargs,
    )
    if args.init_actor:
        steps = transfer_actor(model, args.init_actor)
        print(f"actor from {args.init_actor} ({steps:,} agent-steps); the critic starts fresh")
    elif getattr(model, "actor_anchor", 0) > 0:
        raise ValueError(
            f"actor_anchor={model.actor_anchor} keeps the actor near the one it started from: it needs --init-actor"
        )
    return model


def _continued_overrides(args: TrainArgs, experiment: Experiment) -> dict[str, Any]:
    """The ``-params`` given with ``--trained-agent``, as ``load`` takes them (rl-zoo passes its
    hyperparameters to ``load`` too), so that a continued run can change e.g. its learning rate."""
    given = {"action_noise" if key in ("noise_type", "noise_std") else key for key in args.hyperparams}
    given -= {"n_envs", "n_timesteps", "env_kwargs"}  # the run's own, not the model's
    fixed = sorted(given & {"policy", "policy_kwargs", "buffer_size"})
    if fixed:
        raise ValueError(
            f"-params {fixed} cannot change a --trained-agent model: its networks and replay buffer continue "
            "as they were saved; the other hyperparameters can"
        )
    return {key: experiment.algo_kwargs[key] for key in sorted(given) if key in experiment.algo_kwargs}


def saved_replay_buffer(model_path: Path) -> Path | None:
    """The replay buffer saved with the model at ``model_path``, if any: the checkpoint's own
    (``rl_model_replay_buffer_<steps>_steps.pkl`` beside ``rl_model_<steps>_steps.zip``), or rl-zoo's
    ``replay_buffer.pkl`` in the model's folder. ``--trained-agent`` loads it, as rl-zoo does, so that
    the continued run does not begin its updates on a nearly empty buffer."""
    candidates = [model_path.with_name("replay_buffer.pkl")]
    if model_path.name.startswith("rl_model_"):
        steps = model_path.stem.removeprefix("rl_model_")
        candidates.insert(0, model_path.with_name(f"rl_model_replay_buffer_{steps}.pkl"))
    return next((path for path in candidates if path.is_file()), None)


def resume(run_folder: str | Path, algo: str | None = None, env_id: str | None = None) -> Path:
    """Continue a run in place from its newest checkpoint; returns the folder.

    :raises ValueError: if the folder is not a run, has no checkpoint yet, or is of another algo / env.
    """
    folder = Path(run_folder)
    args_files = list(folder.glob("*/args.yml"))
    if not folder.is_dir() or len(args_files) != 1:
        raise ValueError(f"--resume {run_folder}: not a run folder (no <env>/args.yml inside)")
    stored = yaml.safe_load(args_files[0].read_text())
    args = TrainArgs(**stored)
    for given, kept, what in ((algo, args.algo, "algorithm"), (env_id, args.env, "env")):
        if given is not None and given != kept:
            raise ValueError(f"--resume {run_folder} is a run of {what} {kept!r}, not {given!r}")
    latest = read_latest(folder / "checkpoints")
    if latest is None:
        raise ValueError(f"--resume {run_folder}: the run has no checkpoint yet (checkpoints/latest.yml)")
    experiment = build_experiment(args.algo, args.env, args.hyperparams, args.env_kwargs, args.hyperparams_folder)
    experiment.n_timesteps = stored["n_timesteps"]
    _append_command(folder)
    th.set_num_threads(args.torch_threads)
    session = _next_session(folder)
    env = make_training_env(experiment, args.seed + latest["timesteps"], folder / str(session))
    model = load_model(algo_class(args.algo), folder / "checkpoints" / latest["model"], env, args.device)
    if latest.get("replay_buffer"):
        model.load_replay_buffer(folder / "checkpoints" / latest["replay_buffer"])
    # A --trained-agent run trains n_timesteps on top of the steps its model came with.
    target = run_start(folder / args.env / "sessions.yml") + experiment.n_timesteps
    remaining = target - model.num_timesteps
    print(f"resuming {folder} at {model.num_timesteps:,} of {target:,} agent-steps")
    _learn(model, experiment, args, folder, session, remaining=remaining, reset=False, resumed_at=latest["timesteps"])
    return folder


def load_model(cls: type[BaseAlgorithm], path: str | Path, env: VecEnv, device: str, **overrides: Any) -> BaseAlgorithm:
    """``cls.load`` (with ``overrides`` laid over the saved hyperparameters) with a clear error for a
    missing or unreadable checkpoint."""
    return load_saved(cls, Path(path), "checkpoint", env, device, **overrides)


def machine_description() -> str:
    """The CPU model and core count, for model cards (training speed depends on the machine)."""
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            model = next(line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name"))
    except (OSError, StopIteration):
        model = platform.processor() or platform.machine()
    return f"{model}, {os.cpu_count()} cores"


class SessionRecord:
    """This session's entry of ``sessions.yml`` (steps trained, wall time, machine: what a model card
    reports), rewritten at every checkpoint and at the end, so that a run killed mid-session still
    says how long it trained up to the checkpoint it resumes from. Sessions that began at or after
    the step this one starts from were undone by resuming from an earlier checkpoint and are dropped;
    one that ran past it (killed between writing this record and ``latest.yml``) ends where this one
    begins."""

    def __init__(self, path: Path, steps_from: int, args: TrainArgs) -> None:
        sessions = read_sessions(path)
        earlier = [entry for entry in sessions if entry["steps_from"] < steps_from]
        self.earlier = [{**entry, "steps_to": min(entry["steps_to"], int(steps_from))} for entry in earlier]
        self.path, self.steps_from, self.args, self.start = path, int(steps_from), args, time.perf_counter()

    def write(self, steps_to: int) -> None:
        entry = {
            "steps_from": self.steps_from,
            "steps_to": int(steps_to),
            "wall_seconds": round(time.perf_counter() - self.start, 1),
            "machine": machine_description(),
            "torch_threads": self.args.torch_threads,
            "device": self.args.device,
        }
        _write_yaml(self.path, [*self.earlier, entry])


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Inside, SIGTERM (what ``kill``, a batch scheduler or the end of a session sends) stops training
    as Ctrl-C does, so the run saves its model and a checkpoint instead of losing what it learnt
    since the last one. Outside the main thread (where no handler can be set) it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _learn(
    model: BaseAlgorithm,
    experiment: Experiment,
    args: TrainArgs,
    folder: Path,
    session: int,
    remaining: int,
    reset: bool,
    resumed_at: int | None = None,
) -> None:
    evaluation = RoundupEvalCallback(
        args.env,
        experiment.env_kwargs,
        folder,
        args.eval_freq,
        args.eval_episodes,
        args.n_eval_envs,
        verbose=args.verbose,
        view=experiment.view,
    )
    if resumed_at is not None:
        evaluation.evaluations.truncate(resumed_at)
        evaluation.last_eval = evaluation.evaluations.rows[-1][0] if evaluation.evaluations.rows else 0
    record = SessionRecord(folder / args.env / "sessions.yml", model.num_timesteps, args)
    checkpoint = ResumableCheckpoint(
        folder / "checkpoints", args.save_freq, args.save_replay_buffer, verbose=args.verbose, on_save=record.write
    )
    training_log = TrainingLogCallback(folder / f"{session}.progress.csv")
    try:
        with sigterm_as_interrupt():  # (with nothing to train, learn still sets the callbacks up)
            model.learn(
                max(remaining, 0),
                callback=CallbackList([evaluation, checkpoint, training_log]),
                reset_num_timesteps=reset,
                progress_bar=args.progress,
                tb_log_name=f"{args.algo}_{args.env}",
            )
    except KeyboardInterrupt:
        print(f"\ninterrupted at {model.num_timesteps:,} agent-steps: saving the model and a checkpoint", flush=True)
        save_model(model, folder / f"{args.env}.zip")
        checkpoint.save(interrupted=True)
        training_log.close()  # (SB3 ends the callbacks only when learn returns)
        _close_session(model, folder)
        return
    checkpoint.save()
    if not evaluation.evaluations.rows or evaluation.evaluations.rows[-1][0] < model.num_timesteps:
        evaluation.evaluate()  # the final model always has an evaluation
    save_model(model, folder / f"{args.env}.zip")
    _close_session(model, folder)
    seconds = time.perf_counter() - record.start
    print(f"done: {model.num_timesteps:,} agent-steps in {seconds:.0f} s; saved {folder / args.env}.zip")


def _close_session(model: BaseAlgorithm, folder: Path) -> None:
    """End the session's logs: close the monitor's file (SB3 closes it only with the env) and gzip them."""
    env = model.get_env()
    if env is not None:
        env.close()
    compress_logs(folder)
