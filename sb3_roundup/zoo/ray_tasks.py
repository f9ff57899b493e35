"""What runs on a Ray cluster's nodes for ``compare --ray`` and ``train --optimize --ray``: one stage's
run trained or resumed, one seed scored, one tuning worker; the lock that keeps one writer per run, and
the board the tasks report their progress to. The driver's side is :mod:`sb3_roundup.zoo.ray_executor`.

Every function here takes plain, picklable arguments (a recipe, numbers, paths as strings) and reads
and writes only the log folder, which every node sees at the same absolute path. Ray is imported
inside the functions: this module imports without it.

**One writer per run.** A training task holds an exclusive lock on its run key,
``<log_folder>/ray/locks/<key>.lock`` (``flock``, which the kernel releases when the holding process
dies, node lost or not), for as long as it trains, and writes into the file who holds it. A task
that finds the lock held waits for it (a retry whose previous attempt has not quite died yet), up to
``lock_wait`` seconds, then fails naming the holder. The lock file also marks the key's runs as ones
the executor started, which a later ``compare --ray`` may resume.

**Retries resume.** A retried training task (its node died) finds the unfinished run of its key and
continues it from its newest checkpoint with :func:`sb3_roundup.zoo.train.resume`: step count,
replay buffer and evaluations carry on without a seam. A run whose first attempt died before its
first checkpoint has nothing to resume and is started again.

**Cancelled by a file.** A Ctrl-C on the driver writes ``<log_folder>/ray/cancel-<driver>`` beside
Ray's own cancel. A training checks for it after each rollout (at most every :data:`REPORT_EVERY`
seconds) and stops there as after a Ctrl-C in a terminal, saving its model and a checkpoint; a task
that starts after it (a retry Ray was still placing) stops before it trains. Ray delivers its cancel
as a ``KeyboardInterrupt`` to the attempt it knows of, which a retried attempt was seen to miss; the
file reaches whichever attempt runs, on whichever node.
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import fcntl
import os
import shutil
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import yaml
from stable_baselines3.common.callbacks import BaseCallback

from sb3_roundup.atomic import check_writable, current_umask
from sb3_roundup.protocol import split_seed
from sb3_roundup.zoo.recipes import Recipe
from sb3_roundup.zoo.runs import is_finished, trained_steps
from sb3_roundup.zoo.schedule import Scheduler, plan
from sb3_roundup.zoo.scores import stored_score, validation_score
from sb3_roundup.zoo.train import TrainingInterrupted, recording_command, resume, train

#: The executor's own folder inside a log folder: run key locks, the driver's marker, summaries.
RAY_FOLDER = "ray"
#: Seconds between two progress reports of a training task.
REPORT_EVERY = 2.0


class RunCancelled(RuntimeError):
    """A task stopped by its driver's Ctrl-C (module docstring), its run saved and resumable."""


def cancel_path(log_folder: str | Path, driver: str) -> Path:
    """The file by which driver ``driver`` (its settings' ``driver``) cancels its tasks (module docstring)."""
    return Path(log_folder) / RAY_FOLDER / f"cancel-{driver}"


def cancelled(settings: dict[str, Any]) -> bool:
    """Whether the driver of ``settings`` has cancelled its tasks."""
    return cancel_path(settings["log_folder"], settings["driver"]).exists()


def _stop_if_cancelled(settings: dict[str, Any], name: str) -> None:
    if cancelled(settings):
        raise RunCancelled(f"{name} was cancelled by its driver before it started")


def lock_path(log_folder: str | Path, key: str) -> Path:
    """The lock file of run key ``key`` (module docstring)."""
    return Path(log_folder) / RAY_FOLDER / "locks" / f"{key}.lock"


def node_name() -> str:
    """``host (node 1a2b3c4d)``: where a task runs, for messages."""
    import ray

    return f"{socket.gethostname()} (node {ray.get_runtime_context().get_node_id()[:8]})"


@contextlib.contextmanager
def run_lock(log_folder: str | Path, key: str, wait: float, holder: dict[str, Any]) -> Iterator[Path]:
    """Hold the lock of run key ``key`` inside the block (module docstring); ``holder`` (who and where)
    is written into the lock file, in place: the lock belongs to the file, which a rename would replace.

    :raises RuntimeError: if another process still holds it after ``wait`` seconds, naming it, or if the
        folder's filesystem has no file locks.
    """
    path = lock_path(log_folder, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666 & ~current_umask())
    try:
        deadline = time.monotonic() + wait
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as err:
                if err.errno not in (errno.EAGAIN, errno.EACCES):
                    raise RuntimeError(
                        f"cannot lock {path} ({err.strerror}): the results folder must be on a filesystem with file "
                        "locks (NFS with locking, Lustre, GPFS, a local disk)"
                    ) from None
                if time.monotonic() >= deadline:
                    held = path.read_text().strip().replace("\n", ", ") or "unknown"
                    raise RuntimeError(
                        f"run key {key} is being trained by another process ({held}): waited {wait:.0f} s for its lock {path}"
                    ) from None
                time.sleep(1.0)
        os.ftruncate(fd, 0)
        os.write(fd, yaml.safe_dump(holder, sort_keys=False).encode())
        yield path
    finally:
        os.close(fd)  # (releases the lock)


def check_folder(log_folder: str, marker: str, token: str) -> str | None:
    """On a node: whether it sees the driver's log folder (the marker the driver wrote there holds
    ``token``) and can write into it; ``None`` if so, else what is wrong, naming the node."""
    path = Path(log_folder) / RAY_FOLDER / marker
    where = node_name()
    try:
        seen = path.read_text()
    except OSError as err:
        return f"{where} does not see {path} ({err.strerror})"
    if seen != token:
        return f"{where} sees a {path} the driver did not write (another folder at the same path)"
    try:
        check_writable(path.parent / "probe")
    except ValueError as err:
        return f"{where}: {err}"
    return None


def _check_node(settings: dict[str, Any]) -> None:
    """Refuse to start a task on a node that does not see the driver's log folder (a node that joined
    the cluster after the driver checked them all)."""
    problem = check_folder(settings["log_folder"], settings["marker"], settings["token"])
    if problem is not None:
        raise RuntimeError(f"{problem}: the results folder must be a folder every node sees at the same path")


def board_class() -> type:
    """The class of the progress board, a Ray actor on the driver's node that keeps what the tasks report:
    per task its node, how many times it started (a retry starts again) and its progress. It is made
    here, inside a function, so that Ray ships the class itself rather than a reference to this module:
    the actor's process then starts without importing torch and the zoo, and is ready before the first
    task reports."""

    class ProgressBoard:
        def __init__(self) -> None:
            self.tasks: dict[str, dict[str, Any]] = {}

        def started(self, name: str, where: str, pid: int) -> None:
            import time

            entry = self.tasks.setdefault(name, {"attempts": 0, "nodes": []})
            entry.update(where=where, pid=pid, attempts=entry["attempts"] + 1, started=time.time())
            entry["nodes"].append(where)

        def progress(self, name: str, **fields: Any) -> None:
            self.tasks.setdefault(name, {"attempts": 0, "nodes": []}).update(fields)

        def snapshot(self) -> dict[str, dict[str, Any]]:
            return self.tasks

    return ProgressBoard


class Reporter:
    """A task's line to the board (fire and forget: a lost report only delays the display)."""

    def __init__(self, board: Any, name: str) -> None:
        self.board, self.name = board, name

    def started(self) -> None:
        self.board.started.remote(self.name, node_name(), os.getpid())

    def progress(self, **fields: Any) -> None:
        self.board.progress.remote(self.name, **fields)


class ProgressCallback(BaseCallback):
    """Reports a training's agent-steps (the model's step count, and the count it trains to) every
    :data:`REPORT_EVERY` seconds, and stops the training as a Ctrl-C does once ``cancelled()`` says so,
    looking after a rollout, when its transitions are stored (module docstring)."""

    def __init__(self, reporter: Reporter, cancelled: Callable[[], bool] = lambda: False) -> None:
        super().__init__()
        self.reporter, self.cancelled, self.last, self.looked = reporter, cancelled, 0.0, 0.0
        self.target = 0

    def _on_training_start(self) -> None:
        self.target = int(self.locals.get("total_timesteps", 0))
        self.reporter.progress(steps=self.num_timesteps, target=self.target)

    def _on_step(self) -> bool:
        now = time.monotonic()
        if now - self.last >= REPORT_EVERY:
            self.last = now
            self.reporter.progress(steps=self.num_timesteps, target=self.target)
        return True

    def _on_rollout_end(self) -> None:
        now = time.monotonic()
        if now - self.looked >= REPORT_EVERY:
            self.looked = now
            if self.cancelled():
                raise KeyboardInterrupt("cancelled by the driver")

    def _on_training_end(self) -> None:
        self.reporter.progress(steps=self.num_timesteps, target=self.target)


def train_stage(
    recipe: Recipe,
    preset: str,
    seed: int,
    n_timesteps: int | None,
    index: int,
    key: str,
    settings: dict[str, Any],
    board: Any,
    name: str,
    *after: Any,
) -> dict[str, Any]:
    """Stage ``index`` of ``recipe``'s ``seed`` on ``preset``, whose run key the driver planned as ``key``:
    its run trained, or resumed if it has an unfinished one (a retry, or a run a cancelled
    ``compare --ray`` left), under the key's lock (module docstring). ``after`` are the results of the
    tasks of the stages it starts from (Ray runs this task once they are done). Returns the run folder
    and its agent-steps.

    :raises RuntimeError: if this node computes another key for the stage (another version of the
        package or of its hyperparameter files), or cannot see the driver's log folder.
    """
    import ray

    _check_node(settings)
    reporter = Reporter(board, name)
    reporter.started()
    _stop_if_cancelled(settings, name)
    log_folder = Path(settings["log_folder"])
    stages = plan(recipe, preset, seed, n_timesteps)
    stage = stages[index]
    if stage.key != key:
        raise RuntimeError(
            f"{node_name()} computes run key {stage.key} for {recipe.name} seed {seed} stage {index + 1}, the driver "
            f"{key}: every node needs the same version of sb3-roundup (and of its zoo/hyperparams files)"
        )
    holder = {
        "task": name,
        "host": socket.gethostname(),
        "node_id": ray.get_runtime_context().get_node_id(),
        "pid": os.getpid(),
        "since": datetime.datetime.now().isoformat(timespec="seconds"),
    }
    with run_lock(log_folder, stage.key, settings["lock_wait"], holder):
        scheduler = Scheduler(log_folder, settings["eval_freq"], settings["verbose"], save_freq=settings["save_freq"])
        runs = scheduler.index.runs(recipe.algo, stage.env, stage.key)
        finished = [run for run in runs if is_finished(run, stage.env)]
        callback = ProgressCallback(reporter, lambda: cancelled(settings))
        try:
            with recording_command(settings.get("command")):  # the driver's, not Ray's worker's
                if finished:  # (an earlier attempt finished it, or another driver did)
                    run = finished[0]
                elif runs and (runs[0] / "checkpoints" / "latest.yml").exists():
                    reporter.progress(note=f"resuming {runs[0].name}")
                    run = resume(runs[0], callback=callback)
                else:
                    for dead in runs:  # started by an attempt that died before its first checkpoint: nothing to resume
                        shutil.rmtree(dead)
                    run = train(scheduler.stage_args(recipe, stages, seed, index), callback=callback)
        except TrainingInterrupted as err:
            if not cancelled(settings):
                raise
            at = f" at {err.steps:,} agent-steps" if err.steps is not None else ""
            raise RunCancelled(f"{name} was cancelled by its driver{at}; its run is saved and resumes") from None
    steps = trained_steps(run, stage.env)
    reporter.progress(run=str(run), steps=steps[0] if steps else None, target=steps[1] if steps else None)
    return {"run": str(run), "steps": steps[0] if steps else None}


def score_seed(
    recipe: Recipe,
    preset: str,
    seed: int,
    n_timesteps: int | None,
    settings: dict[str, Any],
    board: Any,
    name: str,
    *after: Any,
) -> dict[str, Any]:
    """Score ``recipe``'s ``seed`` on the validation episodes, as a local ``compare`` does (averaging
    its actor first if the recipe plays one), keeping the score in its run; ``after`` are the results
    of the training tasks it waits for. Returns the run and its success rate."""
    _check_node(settings)
    reporter = Reporter(board, name)
    reporter.started()
    _stop_if_cancelled(settings, name)
    seed0, episodes = split_seed("validation"), settings["n_episodes"]
    scheduler = Scheduler(Path(settings["log_folder"]), settings["eval_freq"], 0, allow_training=False)
    scored = scheduler.scored(
        recipe, preset, seed, n_timesteps, lambda s: stored_score(s, "validation", seed0, episodes) is not None
    )
    record = validation_score(scored, "validation", seed0, episodes)
    reporter.progress(run=str(scored.run), note=f"success {record['success_rate']:.2f}")
    return {"run": str(scored.run), "success_rate": record["success_rate"]}


def worker_suffix(driver: str, index: int) -> str:
    """How the trials of tuning worker ``index`` of one driver end their ``worker`` attribute, whatever
    node and process each attempt of it ran in."""
    return f":ray-{driver}-w{index}"


def take_over(kwargs: dict[str, Any], suffix: str) -> int:
    """Before a tuning worker starts: the trials earlier attempts of it (worker names ending in
    ``suffix``) finished, so that a retry runs only the rest; their trials still marked running died
    with them and are marked failed (no storage but an RDB one has a heartbeat to notice)."""
    import optuna
    from optuna.trial import TrialState

    from sb3_roundup.zoo.tuning import open_storage

    name = kwargs.get("study_name") or f"{kwargs['algo']}_{kwargs['env_id']}"
    default = Path(kwargs["log_folder"]) / kwargs["algo"] / "optuna" / name / "study.db"
    storage = open_storage(kwargs.get("storage"), default)
    if name not in optuna.get_all_study_names(storage):
        return 0
    study = optuna.load_study(study_name=name, storage=storage)
    done = 0
    for trial in study.get_trials(deepcopy=False):
        if not str(trial.user_attrs.get("worker", "")).endswith(suffix):
            continue
        if trial.state == TrialState.RUNNING:
            study.tell(trial.number, state=TrialState.FAIL)
        elif trial.state in (TrialState.COMPLETE, TrialState.PRUNED):
            done += 1
    return done


def tuning_worker(kwargs: dict[str, Any], index: int, settings: dict[str, Any], board: Any, name: str) -> dict[str, Any]:
    """Tuning worker ``index``: :func:`~sb3_roundup.zoo.tuning.optimize` with ``kwargs`` on the shared
    study, as ``host:pid:ray-<driver>-w<index>``; a retry runs only the trials its earlier attempts did
    not finish (:func:`take_over`). Returns its name and the numbers of the trials it ran."""
    from sb3_roundup.zoo.tuning import optimize

    _check_node(settings)
    reporter = Reporter(board, name)
    reporter.started()
    suffix = worker_suffix(settings["driver"], index)
    worker = f"{socket.gethostname()}:{os.getpid()}{suffix}"
    before = take_over(kwargs, suffix)
    n_trials = kwargs["n_trials"] - before
    mine: list[int] = []
    if n_trials > 0:
        study = optimize(**{**kwargs, "n_trials": n_trials}, worker=worker)
        mine = [t.number for t in study.get_trials(deepcopy=False) if str(t.user_attrs.get("worker", "")).endswith(suffix)]
    return {"worker": worker, "trials": mine, "earlier": before}
