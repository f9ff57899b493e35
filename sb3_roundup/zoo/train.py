"""Training runs in rl-baselines3-zoo run folders, that a Ctrl-C or a kill never loses.

A run folder ``<log_folder>/<algo>/<env>_<N>/`` (N the next free number; an earlier run is never
touched) holds::

    <env>.zip                 the final model (also written on Ctrl-C)
    best_model.zip, best.yml  the model with the best evaluation success rate so far, and its score
    evaluations.npz           every evaluation: timesteps, per-episode successes, team rewards, lengths, targets caught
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

import contextlib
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
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from sb3_roundup.algorithms.buffer_file import load_buffer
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
from sb3_roundup.zoo.yaml_io import read_mapping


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
    progress: bool | None = None  # None: a progress bar when stdout is a terminal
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
        check_device(self.device)


#: The torch device types a run may name (``auto``: CUDA where there is one, else the CPU).
DEVICE_TYPES = ("cpu", "cuda", "mps")


def check_device(device: Any) -> None:
    """Refuse a ``--device`` torch cannot train on here, before anything is built or written (torch's own
    error comes late, as a traceback). ``cuda`` without CUDA is allowed: SB3 then trains on the CPU, and
    :func:`device_note` says so."""
    allowed = "cpu, cuda, cuda:N, mps or auto"
    if device == "auto":
        return
    try:
        parsed = th.device(device)
    except (RuntimeError, TypeError):
        raise ValueError(f"--device={device!r} is invalid: allowed {allowed}") from None
    if parsed.type not in DEVICE_TYPES:
        raise ValueError(f"--device={device!r} is invalid: allowed {allowed}")
    if parsed.type == "mps" and not th.backends.mps.is_available():
        raise ValueError(f"--device={device!r}: this machine has no MPS device; allowed here: cpu, cuda (runs on the CPU)")
    count = th.cuda.device_count() if th.cuda.is_available() else 0
    if parsed.type == "cuda" and parsed.index is not None and count and parsed.index >= count:
        raise ValueError(f"--device={device!r}: this machine has {count} CUDA device(s), cuda:0 to cuda:{count - 1}")


def device_note(device: str) -> None:
    """Say once that a run asked for CUDA where there is none trains on the CPU (SB3 falls back silently)."""
    if str(device).startswith("cuda") and not th.cuda.is_available():
        print(f"--device {device}: CUDA is not available on this machine; training runs on the CPU", flush=True)


class TrainingInterrupted(KeyboardInterrupt):
    """A session stopped by SIGINT (Ctrl-C) or SIGTERM, raised once the model and a checkpoint are saved,
    so that callers stop as after any Ctrl-C and the command line exits with the signal's conventional
    status (``exit_status``: 128 + the signal number, 130 and 143), which a scheduler tells from a
    finished run's 0. The run resumes with ``--resume``."""

    def __init__(self, signum: int, steps: int | None = None) -> None:
        super().__init__(f"signal {signal.Signals(signum).name}")
        self.signum, self.steps = int(signum), steps

    @property
    def exit_status(self) -> int:
        return 128 + self.signum


class TrainingFailed(RuntimeError):
    """A session that could not go on (its run folder became unwritable, the disk filled up): the message
    says what happened and which checkpoint the run resumes from; the command line exits with status 1."""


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
    observations shown through the block's ``view`` if it has one. Its info dicts are filled at
    episode ends only, all that training reads."""
    env = make_vec_env(experiment.env_id, experiment.n_envs, seed, step_infos="episode_end", **experiment.env_kwargs)
    env = VecMonitor(env, filename=str(monitor_file), info_keywords=("is_success",))
    return env if experiment.view is None else ViewedVecEnv(env, experiment.view)


def _write_yaml(path: Path, data: Any) -> None:
    with atomic_file(path, mode="w") as file:
        yaml.safe_dump(data, file, sort_keys=False)


def invocation() -> str:
    """This process's command line as a shell would take it (``sb3-roundup compare ...``)."""
    return shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]])


#: The command line a run records in ``command.txt`` when it is not this process's own: a cluster task
#: records its driver's (``sb3_roundup.zoo.ray_tasks``), where its own is Ray's worker.
_recorded_command: str | None = None


@contextmanager
def recording_command(command: str | None) -> Iterator[None]:
    """Inside, runs started or resumed record ``command`` in ``command.txt`` (``None``: this process's)."""
    global _recorded_command
    before, _recorded_command = _recorded_command, command
    try:
        yield
    finally:
        _recorded_command = before


def _append_command(folder: Path) -> None:
    path = folder / "command.txt"
    previous = path.read_text() if path.exists() else ""
    with atomic_file(path, mode="w") as file:
        file.write(previous + (_recorded_command or invocation()) + "\n")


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


def train(args: TrainArgs, callback: BaseCallback | None = None) -> Path:
    """Start a new run; returns its folder. Everything is checked before the run folder is made, and a
    start that fails before its first checkpoint leaves no folder behind (nor an empty ``LOG/ALGO``).
    Ctrl-C or SIGTERM saves the model, replay buffer and a checkpoint, then raises
    :class:`TrainingInterrupted`; a folder that stops taking writes raises :class:`TrainingFailed`.
    ``callback`` (an SB3 callback) runs beside the run's own, e.g. to report progress to a cluster's driver."""
    experiment = build_experiment(args.algo, args.env, args.hyperparams, args.env_kwargs, args.hyperparams_folder)
    if args.n_timesteps is not None:
        experiment.n_timesteps = args.n_timesteps
    key_config = run_key_config(args, experiment)  # (before the folder: a missing --init-actor fails first)
    new_folders = _missing_folders(Path(args.log_folder) / args.algo)
    folder = run_folder_for(args.log_folder, args.algo, args.env, args.uuid)
    env = None
    try:
        _write_yaml(folder / args.env / "config.yml", experiment.hyperparams)
        _write_yaml(folder / args.env / "args.yml", {**dataclasses.asdict(args), "n_timesteps": experiment.n_timesteps})
        write_key(folder, args.env, key_config)
        _append_command(folder)
        th.set_num_threads(args.torch_threads)
        session = _next_session(folder)
        env = make_training_env(experiment, args.seed, folder / str(session))
        model = _new_model(args, experiment, env)
    except BaseException:
        if env is not None:
            env.close()
        _remove_run(folder, new_folders)  # nothing was trained: leave no run folder (nor an empty LOG/ALGO) behind
        raise
    device_note(args.device)
    print(f"training {args.algo} on {args.env} for {experiment.n_timesteps:,} agent-steps; run folder {folder}")
    try:
        _learn(
            model,
            experiment,
            args,
            folder,
            session,
            remaining=experiment.n_timesteps,
            reset=not args.trained_agent,
            callback=callback,
        )
    except Exception:
        if not (folder / "checkpoints" / "latest.yml").exists():  # a run that cannot resume is no run
            _remove_run(folder, new_folders)
        raise
    return folder


def _missing_folders(path: Path) -> list[Path]:
    """``path`` and the folders above it that do not exist yet, deepest first (what a start creates)."""
    missing = []
    while not path.exists() and path != path.parent:
        missing.append(path)
        path = path.parent
    return missing


def _remove_run(folder: Path, new_folders: list[Path]) -> None:
    """Remove a run folder that holds no checkpoint, and the folders its start created if they are
    left empty (best effort: a folder that became unwritable keeps what it has)."""
    shutil.rmtree(folder, ignore_errors=True)
    for parent in new_folders:
        try:
            parent.rmdir()
        except OSError:
            break


def _new_model(args: TrainArgs, experiment: Experiment, env: VecEnv) -> BaseAlgorithm:
    """The model a new run starts from: fresh, a saved one (``--trained-agent``), or fresh with a
    saved actor (``--init-actor``)."""
    cls = algo_class(args.algo)
    if args.trained_agent:
        overrides = _continued_overrides(args, experiment)
        model = load_model(cls, args.trained_agent, env, args.device, hyperparams=experiment.algo_kwargs, **overrides)
        with_buffer = ""
        if hasattr(model, "replay_buffer"):  # off-policy
            buffer = saved_replay_buffer(Path(args.trained_agent))
            if buffer is not None:
                load_replay_buffer_file(model, buffer)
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
    (``rl_model_replay_buffer_<steps>_steps.npz`` beside ``rl_model_<steps>_steps.zip``), or
    ``replay_buffer.npz`` in the model's folder, or the ``.pkl`` of either (an earlier release's, which
    loading refuses with the command that converts it). ``--trained-agent`` loads it, as rl-zoo does, so
    that the continued run does not begin its updates on a nearly empty buffer."""
    stems = ["replay_buffer"]
    if model_path.name.startswith("rl_model_"):
        stems.insert(0, f"rl_model_replay_buffer_{model_path.stem.removeprefix('rl_model_')}")
    candidates = [model_path.with_name(stem + suffix) for suffix in (".npz", ".pkl") for stem in stems]
    return next((path for path in candidates if path.is_file()), None)


def resume(
    run_folder: str | Path, algo: str | None = None, env_id: str | None = None, callback: BaseCallback | None = None
) -> Path:
    """Continue a run in place from its newest checkpoint; returns the folder (``callback`` as for :func:`train`).

    Everything is read and checked (``args.yml``, ``latest.yml``, the checkpoint and its replay buffer)
    before anything is written: a resume that fails leaves the folder as it was. One that starts removes
    what a killed session left behind (:func:`remove_leftovers`).

    :raises ValueError: if the folder is not a run, has no checkpoint yet, is of another algo / env, or a
        file it resumes from is missing, damaged or of an unknown kind (naming the file).
    """
    folder = Path(run_folder)
    args_files = list(folder.glob("*/args.yml"))
    if not folder.is_dir() or len(args_files) != 1:
        raise ValueError(f"--resume {run_folder}: not a run folder (no <env>/args.yml inside)")
    args, n_timesteps = _stored_args(args_files[0])
    for given, kept, what in ((algo, args.algo, "algorithm"), (env_id, args.env, "env")):
        if given is not None and given != kept:
            raise ValueError(f"--resume {run_folder} is a run of {what} {kept!r}, not {given!r}")
    latest = _checkpoint_to_resume(folder / "checkpoints")
    experiment = build_experiment(args.algo, args.env, args.hyperparams, args.env_kwargs, args.hyperparams_folder)
    experiment.n_timesteps = n_timesteps
    if args.progress is False:  # (runs started before the bar was automatic stored False for "not asked")
        args.progress = None
    th.set_num_threads(args.torch_threads)
    session = _next_session(folder)
    monitor = folder / str(session)
    env = make_training_env(experiment, args.seed + latest["timesteps"], monitor)
    try:
        checkpoint = folder / "checkpoints" / latest["model"]
        model = load_model(algo_class(args.algo), checkpoint, env, args.device, hyperparams=experiment.algo_kwargs)
        if latest.get("replay_buffer"):
            load_replay_buffer_file(model, folder / "checkpoints" / latest["replay_buffer"])
    except BaseException:
        env.close()
        monitor.with_name(f"{session}.monitor.csv").unlink(missing_ok=True)  # (VecMonitor wrote its header)
        raise
    remove_leftovers(folder, latest)
    _append_command(folder)
    device_note(args.device)
    # A --trained-agent run trains n_timesteps on top of the steps its model came with.
    target = run_start(folder / args.env / "sessions.yml") + experiment.n_timesteps
    remaining = target - model.num_timesteps
    print(f"resuming {folder} at {model.num_timesteps:,} of {target:,} agent-steps")
    _learn(
        model,
        experiment,
        args,
        folder,
        session,
        remaining=remaining,
        reset=False,
        resumed_at=latest["timesteps"],
        callback=callback,
    )
    return folder


def _stored_args(path: Path) -> tuple[TrainArgs, int]:
    """A run's ``<env>/args.yml`` as :class:`TrainArgs` and the run's ``n_timesteps``, checked: a file that
    is not YAML, lacks a key ``train`` writes or has one it does not is a ``ValueError`` naming the keys."""
    where = f"cannot resume: {path}"
    stored = read_mapping(path, where, "of train's arguments")
    fields = dataclasses.fields(TrainArgs)
    allowed = {f.name for f in fields} | {"n_timesteps"}
    unknown = sorted(set(map(str, stored)) - allowed)
    if unknown:
        raise ValueError(f"{where} has unknown key(s) {unknown}; allowed: {sorted(allowed)}")
    required = [f.name for f in fields if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    missing = [key for key in [*required, "n_timesteps"] if key not in stored]
    if missing:
        raise ValueError(f"{where} lacks {missing}: it is cut short, or was not written by sb3-roundup train")
    for key in ("hyperparams", "env_kwargs"):
        if key in stored and not isinstance(stored[key], dict):
            raise ValueError(f"{where}: {key} must be a mapping, got {stored[key]!r}")
    n_timesteps = stored.pop("n_timesteps")
    if isinstance(n_timesteps, bool) or not isinstance(n_timesteps, int) or n_timesteps < 0:
        raise ValueError(f"{where}: n_timesteps={n_timesteps!r} is invalid: must be an integer >= 0")
    try:
        return TrainArgs(**stored), n_timesteps
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None


def _checkpoint_to_resume(checkpoints: Path) -> dict[str, Any]:
    """What ``checkpoints/latest.yml`` says, checked: valid YAML naming a step count and a model file (and a
    replay buffer, or none) that exist; anything else is a ``ValueError`` naming the file and what is wrong."""
    path = checkpoints / "latest.yml"
    where = f"cannot resume: {path}"
    if not path.exists():
        raise ValueError(f"--resume {checkpoints.parent}: the run has no checkpoint yet (checkpoints/latest.yml)")
    latest = read_mapping(path, where, "with timesteps, model and replay_buffer")
    steps = latest.get("timesteps")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise ValueError(f"{where}: timesteps={steps!r} is invalid: must be the checkpoint's step count, an integer >= 0")
    for key, optional in (("model", False), ("replay_buffer", True)):
        name = latest.get(key)
        if name is None and optional:
            continue
        if not isinstance(name, str) or Path(name).name != name or not name:
            raise ValueError(f"{where}: {key}={name!r} is invalid: must name a file in {checkpoints}")
        if not (checkpoints / name).is_file():
            raise ValueError(f"{where} names {key} {name}, which is not in {checkpoints}")
    return latest


def load_replay_buffer_file(model: BaseAlgorithm, path: Path) -> None:
    """Load the replay buffer at ``path`` (``.npz``, read as arrays: :mod:`sb3_roundup.algorithms.buffer_file`)
    into ``model``; a pickled one (``.pkl``, an earlier release's) is refused with the command that converts
    it, and a file that cannot be read as one (cut short by a kill or a full disk, or something else) is a
    ``ValueError`` naming it, not a traceback."""
    try:
        load_buffer(model, path)
    except ValueError:
        raise
    except Exception as err:  # noqa: BLE001 - a damaged file surfaces as many exception types
        why = f"{type(err).__name__}: {err}"
        raise ValueError(f"replay buffer {path} cannot be read ({why}): it is damaged, or not a replay buffer") from None


#: Hidden temporary files of :mod:`sb3_roundup.atomic` (``.<name>.<random>.tmp<suffix>``).
TEMPORARY_FILES = ".*.tmp*"


def remove_leftovers(folder: Path, latest: dict[str, Any]) -> list[Path]:
    """Remove what a killed session leaves in its run folder and returns the paths: the hidden temporary
    files of atomic writes it was making, and replay buffers of checkpoints older than the newest
    (``checkpoints/`` keeps only that one's, a buffer of a million agent-steps being 100 MB or more; a
    kill between naming the new checkpoint and deleting the old buffer leaves the old one). Whatever the
    buffer's format, any ``rl_model_replay_buffer_*`` file that ``latest.yml`` does not name goes."""
    leftovers = [path for path in folder.rglob(TEMPORARY_FILES) if path.is_file()]
    keep = latest.get("replay_buffer")
    leftovers += [
        path
        for path in (folder / "checkpoints").glob("rl_model_replay_buffer_*")
        if path.is_file() and path.name != keep and path not in leftovers
    ]
    size = 0
    for path in leftovers:
        size += path.stat().st_size
        path.unlink(missing_ok=True)
    if leftovers:
        names = ", ".join(str(path.relative_to(folder)) for path in leftovers[:3]) + (", ..." * (len(leftovers) > 3))
        print(f"removed {len(leftovers)} leftover file(s) of a stopped session ({size / 1e6:.1f} MB): {names}")
    return leftovers


def load_model(
    cls: type[BaseAlgorithm],
    path: str | Path,
    env: VecEnv,
    device: str,
    hyperparams: dict[str, Any] | None = None,
    **overrides: Any,
) -> BaseAlgorithm:
    """The checkpoint at ``path`` read as data (``load_saved``; with ``overrides`` laid over the saved
    hyperparameters, and the run's ``hyperparams`` for what the file holds only as code), with a clear
    error for a missing or unreadable checkpoint."""
    return load_saved(cls, Path(path), "checkpoint", env, device, hyperparams=hyperparams, **overrides)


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
        raise TrainingInterrupted(signum)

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
    callback: BaseCallback | None = None,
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
        evaluation.resumed = True
    record = SessionRecord(folder / args.env / "sessions.yml", model.num_timesteps, args)
    checkpoint = ResumableCheckpoint(
        folder / "checkpoints", args.save_freq, args.save_replay_buffer, verbose=args.verbose, on_save=record.write
    )
    training_log = TrainingLogCallback(folder / f"{session}.progress.csv")
    try:
        try:
            with sigterm_as_interrupt():  # (with nothing to train, learn still sets the callbacks up)
                model.learn(
                    max(remaining, 0),
                    callback=CallbackList([evaluation, checkpoint, training_log, *([callback] if callback else [])]),
                    log_interval=log_interval_for(model),
                    reset_num_timesteps=reset,
                    progress_bar=sys.stdout.isatty() if args.progress is None else args.progress,
                    tb_log_name=f"{args.algo}_{args.env}",
                )
        except KeyboardInterrupt as err:
            print(f"\ninterrupted at {model.num_timesteps:,} agent-steps: saving the model and a checkpoint", flush=True)
            save_model(model, folder / f"{args.env}.zip")
            checkpoint.save(interrupted=True)
            training_log.close()  # (SB3 ends the callbacks only when learn returns)
            _close_session(model, folder)
            print(f"saved; continue with: sb3-roundup train --resume {folder}", flush=True)
            raise TrainingInterrupted(getattr(err, "signum", signal.SIGINT), model.num_timesteps) from None
        checkpoint.save()
        if not evaluation.evaluations.rows or evaluation.evaluations.rows[-1][0] < model.num_timesteps:
            evaluation.evaluate()  # the final model always has an evaluation
        save_model(model, folder / f"{args.env}.zip")
        _close_session(model, folder)
    except OSError as err:
        _stop_unwritable(model, checkpoint, training_log, folder, err)
    seconds = time.perf_counter() - record.start
    print(f"done: {model.num_timesteps:,} agent-steps in {seconds:.0f} s; saved {folder / args.env}.zip")


def log_interval_for(model: BaseAlgorithm) -> int:
    """``learn``'s ``log_interval`` that prints SB3's log table once per round of episodes: off-policy
    algorithms count it in episodes and dump the table each time the count passes a multiple, so with
    the default 4 and 24 agent slots ending their episodes together it printed six times per step
    count. One slot count per table prints it at most once per step (about once per episode length);
    on-policy algorithms count rollouts (once per rollout, their default)."""
    env = model.get_env()
    return max(1, env.num_envs) if isinstance(model, OffPolicyAlgorithm) and env is not None else 1


def _stop_unwritable(
    model: BaseAlgorithm, checkpoint: ResumableCheckpoint, training_log: TrainingLogCallback, folder: Path, err: OSError
) -> None:
    """End a session whose run folder stopped taking writes (made read-only, disk full): try once more to
    save a checkpoint (a full disk may have room for it), end the logs as far as they go, and raise a
    :class:`TrainingFailed` saying what happened and which checkpoint the run resumes from. Atomic
    writes leave the last good checkpoint and ``latest.yml`` naming it as they were."""
    steps = model.num_timesteps
    with contextlib.suppress(OSError):
        checkpoint.save(interrupted=True)
    with contextlib.suppress(OSError, ValueError):
        training_log.close()
    with contextlib.suppress(OSError):
        _close_session(model, folder)
    what = f"cannot write {err.filename}: {err.strerror}" if err.filename else f"{err.strerror or err}"
    latest = None
    with contextlib.suppress(OSError, yaml.YAMLError):
        latest = read_latest(folder / "checkpoints")
    if latest is None:
        kept = "no checkpoint was written, so there is nothing to resume"
    else:
        kept = (
            f"the run keeps its checkpoint at {latest['timesteps']:,} agent-steps; once the folder takes writes "
            f"again, continue with: sb3-roundup train --resume {folder}"
        )
    raise TrainingFailed(f"training stopped at {steps:,} agent-steps: {what}; {kept}") from None


def _close_session(model: BaseAlgorithm, folder: Path) -> None:
    """End the session's logs: close the monitor's file (SB3 closes it only with the env) and gzip them."""
    env = model.get_env()
    if env is not None:
        env.close()
    compress_logs(folder)
