"""Ray as the executor of the protocol: ``compare``'s missing runs and the tuning workers as Ray tasks
on a cluster (``sb3-roundup compare ... --ray ADDRESS``, ``sb3-roundup train ALGO --optimize --storage URL
--ray ADDRESS --n-workers K``), scheduled and retried by Ray, not by a scheduler of our own. This is the
driver's side; what runs on the nodes is :mod:`sb3_roundup.zoo.ray_tasks`. Ray is an optional extra
(``pip install -e ".[ray]"``), imported only here and only under ``--ray``.

**compare.** The driver plans every trained recipe's seeds as the local scheduler would
(:meth:`~sb3_roundup.zoo.schedule.Scheduler.missing`). Each run still missing is one training task,
one per run key (recipes that share a stage share its task), depending on the task of the stage it
starts from; each seed is then one scoring task on the validation episodes, which keeps its score
in the run. When every task has ended, ``compare`` reads the runs and scores back exactly as a local
``compare`` does and writes the same table and figures, without the seeds whose run failed.

**Where files live.** Every task reads and writes the one log folder, which must be a folder every
node sees at the same absolute path (a cluster's shared filesystem). The driver writes a marker
into ``<log_folder>/ray/`` and, before anything is submitted, has every node read it and write
beside it: a node that cannot is a clear error naming it.

**Faults.** A task whose node dies is retried by Ray (``max_retries``); a retried training task takes
its key's lock once the dead attempt's is gone and resumes the run from its newest checkpoint. A task
that raises (bad hyperparameters, a damaged file) is not retried (``retry_exceptions=False``): it fails
once, its error goes into the summary, the seeds that needed it are left out, and the others go on.
Ctrl-C on the driver cancels every task: a running training stops as after a Ctrl-C in a terminal,
saves its model and a checkpoint (told by Ray's cancel and by a file in the log folder, which reaches
a retried attempt too: :mod:`~sb3_roundup.zoo.ray_tasks`); the driver waits for that (a second
Ctrl-C stops them at once, losing the steps since their last checkpoint). The runs are then resumed
by the next ``compare --ray`` of the same log folder.

**Progress.** The tasks report to a small actor on the driver's node; the driver shows each task as
queued, running (where, which attempt, agent-steps done), finished or failed, as a live table on a
terminal or a line per change otherwise, and writes the summary ``<log_folder>/ray/<what>_<time>.md``.
"""

from __future__ import annotations

import contextlib
import datetime
import logging
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sb3_roundup.atomic import atomic_file, check_writable
from sb3_roundup.protocol import split_seed
from sb3_roundup.zoo.recipes import Recipe
from sb3_roundup.zoo.schedule import Scheduler
from sb3_roundup.zoo.scores import stored_score
from sb3_roundup.zoo.train import TrainingFailed, invocation

#: Seconds a training task waits for its run key's lock (an NFS client's lock outlives a crashed
#: node until the server's lease ends).
LOCK_WAIT = 300.0
#: Seconds the driver waits for every node to answer its check of the log folder.
CHECK_TIMEOUT = 180.0
#: Seconds the driver waits, after a Ctrl-C, for the cancelled trainings to save their checkpoints.
CANCEL_WAIT = 300.0
#: Seconds between two looks at the tasks.
POLL = 1.0
#: Seconds between two overview lines when the output is not a terminal.
OVERVIEW_EVERY = 60.0
#: Rows of the live table: every task while they fit, else only the running and failed ones.
TABLE_ROWS = 30


@dataclass(frozen=True)
class RayOptions:
    """How ``--ray`` runs tasks: the cluster's ``address`` (``auto``: the cluster this machine belongs to;
    ``HOST:PORT``: its head node), the CPUs each task reserves, the retries of a task whose node died,
    and the seconds a training task waits for its run key's lock."""

    address: str
    cpus_per_task: float = 1.0
    max_retries: int = 3
    lock_wait: float = LOCK_WAIT

    def __post_init__(self) -> None:
        if not self.address:
            raise ValueError("--ray needs the cluster's address: auto (the cluster of this machine) or HEAD_HOST:PORT")
        if not self.cpus_per_task > 0:
            raise ValueError(f"--cpus-per-task={self.cpus_per_task} is invalid: must be > 0 (Ray accepts fractions)")
        if self.max_retries < 0:
            raise ValueError(f"--max-retries={self.max_retries} is invalid: must be >= 0")


class RunsFailed(TrainingFailed):
    """Some of a cluster's tasks failed; the table was written from the others (``out``, ``results``)
    and the summary names each failure and its error."""

    def __init__(self, message: str, out: Path | None = None, results: Any = None, summary: Path | None = None) -> None:
        super().__init__(message)
        self.out, self.results, self.summary = out, results, summary


@dataclass
class Task:
    """One Ray task as the driver follows it."""

    name: str
    kind: str  # "train", "score" or "tune"
    what: str  # the row's description: recipe, seed, stage, env
    key: str | None = None
    after: list[Task] = field(default_factory=list)
    recipe: Recipe | None = None
    seed: int | None = None
    stage: int | None = None  # a training task's stage index
    ref: Any = None
    state: str = "queued"  # queued, running, finished, failed, skipped (a task it needed failed), cancelled
    attempts: int = 0
    where: str = ""
    steps: int | None = None
    target: int | None = None
    note: str = ""
    result: Any = None
    error: str = ""
    started: float | None = None  # when its last attempt started (the board's clock: the driver's node)
    ended: float | None = None

    @property
    def seconds(self) -> float | None:
        """How long its last attempt ran."""
        return None if self.started is None or self.ended is None else max(0.0, self.ended - self.started)

    def progress(self) -> str:
        if self.steps is None:
            return self.note
        done = f"{self.steps:,}" + (f" / {self.target:,}" if self.target else "")
        return done + (" agent-steps" if self.kind != "tune" else " trials")


@dataclass
class ClusterReport:
    """What a cluster run did: every task, and the summary written."""

    tasks: list[Task]
    summary: Path

    def failed_seeds(self) -> set[tuple[str, int]]:
        """``(recipe, seed)`` of every seed whose scoring task did not finish (its run failed, or it did)."""
        return {(task.recipe.name, task.seed) for task in self.tasks if task.kind == "score" and task.state != "finished"}

    def failures(self) -> list[Task]:
        """The tasks that failed by their own error (not those skipped because a task they needed failed)."""
        return [task for task in self.tasks if task.state == "failed"]


def import_ray() -> Any:
    """The ``ray`` module, or a ``ValueError`` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ValueError('--ray needs Ray 2.x, which is not installed here: pip install "sb3-roundup[ray]"') from None
    if not ray.__version__.startswith("2."):
        raise ValueError(f"--ray needs Ray 2.x; this is Ray {ray.__version__}: pip install 'ray>=2,<3'")
    return ray


@contextlib.contextmanager
def connected(address: str) -> Iterator[Any]:
    """Connected to the Ray cluster at ``address`` inside the block (a connection this process already
    has is used as it is, and kept). The tasks' output stays in Ray's worker logs on their nodes."""
    ray = import_ray()
    if ray.is_initialized():
        yield ray
        return
    try:
        ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
    except Exception as err:  # noqa: BLE001 - Ray raises ConnectionError, RuntimeError, ValueError, ...
        raise ValueError(f"cannot connect to the Ray cluster at --ray {address}: {_first_line(err)}") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def _first_line(err: BaseException) -> str:
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return f"{type(err).__name__}: {lines[0]}" if lines else type(err).__name__


def error_line(err: BaseException) -> str:
    """A task's error in one line: the exception the task raised (Ray wraps it with its traceback)."""
    cause = getattr(err, "cause", None)
    if cause is not None and not hasattr(cause, "cause"):
        return _first_line(cause)
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return lines[-1] if lines else type(err).__name__


@contextlib.contextmanager
def shared_folder(ray: Any, log_folder: Path) -> Iterator[dict[str, str]]:
    """Check that every node of the cluster sees ``log_folder`` and can write there (module docstring);
    inside the block the driver's marker stays, which each task checks again on its own node.

    :raises ValueError: naming the nodes that cannot, and why.
    """
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    from sb3_roundup.zoo.ray_tasks import RAY_FOLDER, cancel_path, check_folder

    try:
        check_writable(log_folder / RAY_FOLDER / "probe")
    except ValueError as err:
        raise ValueError(f"the results folder {log_folder} must take new files: {err}") from None
    token = uuid.uuid4().hex
    marker = f"driver-{token[:12]}.txt"
    with atomic_file(log_folder / RAY_FOLDER / marker, mode="w") as file:
        file.write(token)
    try:
        nodes = [node for node in ray.nodes() if node["Alive"] and node["Resources"].get("CPU", 0) > 0]
        if not nodes:
            raise ValueError("the Ray cluster has no node with a CPU to run tasks on")
        probe = ray.remote(num_cpus=0, max_retries=0)(check_folder)
        refs = {
            f"{node['NodeManagerHostname']} (node {node['NodeID'][:8]})": probe.options(
                scheduling_strategy=NodeAffinitySchedulingStrategy(node["NodeID"], soft=False)
            ).remote(str(log_folder), marker, token)
            for node in nodes
        }
        ready, late = ray.wait(list(refs.values()), num_returns=len(refs), timeout=CHECK_TIMEOUT)
        problems, unchecked = [], []
        for where, ref in refs.items():
            if ref in late:
                ray.cancel(ref, force=True)
                unchecked.append(f"{where} did not answer within {CHECK_TIMEOUT:.0f} s")
                continue
            try:
                problem = ray.get(ref)
            except Exception as err:  # noqa: BLE001 - a node that is gone (or going) cannot run it
                unchecked.append(f"{where} could not run the check ({error_line(err)})")
                continue
            if problem:
                problems.append(problem)
        if problems or len(unchecked) == len(refs):
            raise ValueError(
                f"the results folder {log_folder} must be a folder every node of the cluster sees at that same path "
                f"and can write to (a shared filesystem): {'; '.join(problems + unchecked)}"
            )
        for line in unchecked:  # (its tasks check the folder again, and fail naming it if it cannot see it)
            print(f"note: {line}; its tasks check the folder themselves", flush=True)
        yield {"log_folder": str(log_folder), "marker": marker, "token": token, "driver": token[:8]}
    finally:
        (log_folder / RAY_FOLDER / marker).unlink(missing_ok=True)
        cancel_path(log_folder, token[:8]).unlink(missing_ok=True)


def folder_cancel(folder: dict[str, str]) -> Path:
    """The cancel file of the driver whose :func:`shared_folder` block gave ``folder``."""
    from sb3_roundup.zoo.ray_tasks import cancel_path

    return cancel_path(folder["log_folder"], folder["driver"])


def _board(ray: Any) -> Any:
    """The progress board actor (:func:`~sb3_roundup.zoo.ray_tasks.board_class`), on the driver's own node
    (it ends with the driver), once it is ready: the first reports of a task then reach it even if the
    task's node dies soon after."""
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    from sb3_roundup.zoo.ray_tasks import board_class

    here = ray.get_runtime_context().get_node_id()
    actor = ray.remote(num_cpus=0, max_restarts=0)(board_class())
    board = actor.options(scheduling_strategy=NodeAffinitySchedulingStrategy(here, soft=False)).remote()
    ray.get(board.snapshot.remote(), timeout=CHECK_TIMEOUT)
    return board


class Display:
    """The tasks as they go: a live rich table on a terminal, else a line per task that starts (again),
    ends or fails, and every :data:`OVERVIEW_EVERY` seconds a line of the counts and agent-steps."""

    def __init__(self, title: str, verbose: int) -> None:
        from rich.console import Console

        self.console, self.title, self.verbose = Console(), title, verbose
        self.live: Any = None
        self.shown: dict[str, tuple[str, int]] = {}
        self.overview = time.monotonic()

    def __enter__(self) -> Display:
        if self.verbose and self.console.is_terminal:
            from rich.live import Live

            self.live = Live(console=self.console, auto_refresh=False)
            self.live.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.live is not None:
            self.live.__exit__(*exc)

    def update(self, tasks: list[Task]) -> None:
        if not self.verbose:
            return
        if self.live is not None:
            self.live.update(self._table(tasks), refresh=True)
            return
        for task in tasks:
            state = (task.state, task.attempts if task.state == "running" else 0)
            if self.shown.setdefault(task.name, ("queued", 0)) != state:
                self.shown[task.name] = state
                print(f"[{counts(tasks)}] {task.name}: {_described(task)}", flush=True)
        if time.monotonic() - self.overview >= OVERVIEW_EVERY:
            self.overview = time.monotonic()
            print(f"[{_overview(tasks)}]", flush=True)

    def _table(self, tasks: list[Task]) -> Any:
        from rich.table import Table

        table = Table(title=f"{self.title}: {_overview(tasks)}", title_justify="left")
        for column in ("task", "what", "state", "where", "attempt", "progress"):
            table.add_column(column)
        colours = {"finished": "green", "failed": "red", "skipped": "red", "running": "cyan", "cancelled": "yellow"}
        shown = tasks if len(tasks) <= TABLE_ROWS else [t for t in tasks if t.state not in ("queued", "finished")]
        for task in shown[:TABLE_ROWS]:
            state = f"[{colours.get(task.state, 'white')}]{task.state}[/]"
            attempt = str(task.attempts) if task.attempts else ""
            table.add_row(task.name, task.what, state, task.where, attempt, task.error or task.progress())
        return table


def steps_done(tasks: list[Task]) -> str:
    """The training tasks' agent-steps done, of those they train to (as far as reported)."""
    trainings = [task for task in tasks if task.kind == "train"]
    done = sum(task.steps or 0 for task in trainings)
    target = sum(task.target or 0 for task in trainings)
    return f"{done:,} of {target:,} agent-steps reported" if trainings else ""


def _overview(tasks: list[Task]) -> str:
    return "; ".join(part for part in (counts(tasks), steps_done(tasks)) if part)


def counts(tasks: list[Task]) -> str:
    states = [task.state for task in tasks]
    shown = ("queued", "running", "finished", "failed", "skipped", "cancelled")
    return ", ".join(f"{states.count(s)} {s}" for s in shown if s in states)


def _described(task: Task) -> str:
    if task.state == "running":
        again = f", attempt {task.attempts}" if task.attempts > 1 else ""
        return f"running on {task.where}{again}" + (f": {task.progress()}" if task.progress() else "")
    if task.state in ("failed", "skipped"):
        return f"{task.state}: {task.error}"
    return task.state + (f" ({task.progress()})" if task.progress() else "")


def _refresh(task: Task, entry: dict[str, Any]) -> None:
    """Lay a task's report from the board over what the driver knows."""
    task.attempts = max(task.attempts, int(entry.get("attempts", 0)))
    task.where = entry.get("where", task.where)
    task.started = entry.get("started", task.started)
    for name in ("steps", "target", "note"):
        if entry.get(name) is not None:
            setattr(task, name, entry[name])
    if task.state == "queued" and task.attempts:
        task.state = "running"


def run_tasks(
    ray: Any,
    tasks: list[Task],
    board: Any,
    title: str,
    verbose: int,
    poll: Callable[[list[Task]], None] | None = None,
    cancel_file: Path | None = None,
) -> None:
    """Follow submitted ``tasks`` until each has finished or failed, showing them as they go; ``poll``
    adds what the board does not know (a study's trial counts). Ctrl-C cancels them (module docstring),
    writing ``cancel_file`` for the tasks to find, and raises ``KeyboardInterrupt`` once they have stopped."""
    pending = {task.ref: task for task in tasks}
    with Display(title, verbose) as display:
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=len(pending), timeout=POLL)
                done = {id(pending.pop(ref)) for ref in ready}
                _collect(ray, [task for task in tasks if id(task) in done])  # (in plan order: a task after those it needs)
                _look(ray, board, tasks, poll)
                display.update(tasks)
        except KeyboardInterrupt:
            _cancel(ray, [task for task in tasks if task.ref in pending], cancel_file)
            _look(ray, board, tasks, None)
            display.update(tasks)
            raise


def _collect(ray: Any, done: list[Task]) -> None:
    from ray.exceptions import TaskCancelledError

    from sb3_roundup.zoo.ray_tasks import RunCancelled

    for task in done:
        try:
            task.result = ray.get(task.ref)
            task.state = "finished"
        except (TaskCancelledError, RunCancelled):  # (Ray's cancel, or the task's own stop at the cancel file)
            task.state = "cancelled"
        except Exception as err:  # noqa: BLE001 - whatever the task raised is its failure
            upstream = [t.name for t in task.after if t.state in ("failed", "skipped")]
            task.state = "skipped" if upstream else "failed"
            task.error = f"not run: {', '.join(upstream)} failed" if upstream else error_line(err)
        task.ended = time.time()


def _look(ray: Any, board: Any, tasks: list[Task], poll: Callable[[list[Task]], None] | None) -> None:
    from ray.exceptions import GetTimeoutError, RayError

    try:
        snapshot = ray.get(board.snapshot.remote(), timeout=10)
    except (GetTimeoutError, RayError):
        snapshot = {}
    for task in tasks:
        if task.name in snapshot:
            _refresh(task, snapshot[task.name])
    if poll is not None:
        poll(tasks)


def _cancel(ray: Any, pending: list[Task], cancel_file: Path | None) -> None:
    """Cancel the tasks still pending, and wait for the running ones to save and stop."""
    print(
        f"\ninterrupted: cancelling {len(pending)} task(s); the running trainings save a checkpoint and stop "
        f"(Ctrl-C again to stop them at once)",
        flush=True,
    )
    if cancel_file is not None:
        cancel_file.touch()
    for task in pending:
        ray.cancel(task.ref)
    refs = [task.ref for task in pending]
    try:
        ray.wait(refs, num_returns=len(refs), timeout=CANCEL_WAIT)
    except KeyboardInterrupt:
        for ref in refs:
            ray.cancel(ref, force=True)
        ray.wait(refs, num_returns=len(refs), timeout=60)
    _collect(ray, pending)
    for task in pending:
        if task.state not in ("finished", "failed", "skipped"):
            task.state = "cancelled"


def write_summary(path: Path, title: str, lines: list[str], tasks: list[Task]) -> Path:
    """The summary of a cluster run: ``lines``, then a table of every task (state, attempts, nodes,
    progress, seconds, run or error)."""
    rows = [
        f"# {title}",
        "",
        *lines,
        "",
        f"Tasks: {counts(tasks)}.",
        "",
        "| task | what | state | attempts | last node | progress | seconds | run or error |",
        "|---|---|---|---:|---|---|---:|---|",
    ]
    for task in tasks:
        result = task.result if isinstance(task.result, dict) else {}
        outcome = task.error or str(result.get("run", result.get("worker", "")))
        seconds = f"{task.seconds:.0f}" if task.seconds is not None else ""
        cells = [task.name, task.what, task.state, str(task.attempts), task.where, task.progress(), seconds, outcome]
        rows.append("| " + " | ".join(cell.replace("|", "/") for cell in cells) + " |")
    with atomic_file(path, mode="w") as file:
        file.write("\n".join(rows) + "\n")
    return path


def _summary_path(log_folder: Path, what: str) -> Path:
    from sb3_roundup.zoo.ray_tasks import RAY_FOLDER

    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    return log_folder / RAY_FOLDER / f"{what}_{stamp}.md"


def _remote(ray: Any, function: Callable[..., Any], options: RayOptions, name: str) -> Any:
    return ray.remote(function).options(
        num_cpus=options.cpus_per_task, max_retries=options.max_retries, retry_exceptions=False, name=name
    )


def compare_on_ray(
    recipes: list[Recipe],
    env_id: str,
    seeds: int,
    n_timesteps: int | None,
    log_folder: str | Path,
    n_episodes: int,
    eval_freq: int | None,
    save_freq: int | None,
    options: RayOptions,
    verbose: int = 1,
) -> ClusterReport:
    """Train and score on the cluster every trained recipe's seeds that are missing (module docstring);
    ``compare`` then reads them back. Returns the report; a Ctrl-C raises ``KeyboardInterrupt`` once the
    tasks have stopped.

    :raises ValueError: for a cluster that cannot be reached, a log folder some node cannot see or write,
        or a run of a key that another process left unfinished (as a local ``compare`` refuses it).
    """
    from sb3_roundup.zoo.ray_tasks import score_seed, train_stage

    log_folder = Path(log_folder).resolve()
    tasks = plan_tasks(recipes, env_id, seeds, n_timesteps, log_folder, n_episodes, eval_freq, save_freq)
    trainings = [task for task in tasks if task.kind == "train"]
    line = (
        f"compare --ray {options.address}: {len(trainings)} run(s) to train or resume and {len(tasks) - len(trainings)} "
        f"seed(s) to score on {env_id}, {options.cpus_per_task:g} CPU(s) per task, up to {options.max_retries} "
        f"retries of a task whose node is lost; results folder {log_folder}"
    )
    if verbose:
        print(line, flush=True)
    summary = _summary_path(log_folder, f"compare_{env_id}")
    if not tasks:
        return ClusterReport([], write_summary(summary, f"compare {env_id}", [line], []))
    with connected(options.address) as ray, shared_folder(ray, log_folder) as folder:
        board = _board(ray)
        settings = {
            **folder,
            "lock_wait": options.lock_wait,
            "eval_freq": eval_freq,
            "save_freq": save_freq,
            "verbose": verbose,
            "n_episodes": n_episodes,
            "command": invocation(),  # what the runs record in command.txt
        }
        for task in tasks:  # (in plan order: a task's dependencies are submitted before it)
            function, which = (train_stage, [task.stage, task.key]) if task.kind == "train" else (score_seed, [])
            task.ref = _remote(ray, function, options, task.name).remote(
                task.recipe, env_id, task.seed, n_timesteps, *which, settings, board, task.name, *[t.ref for t in task.after]
            )
        try:
            run_tasks(ray, tasks, board, f"compare {env_id} on Ray", verbose, cancel_file=folder_cancel(folder))
        finally:
            write_summary(summary, f"compare {env_id} on the Ray cluster {options.address}", [line], tasks)
            if verbose:
                print(f"summary of the cluster's tasks: {summary}", flush=True)
    return ClusterReport(tasks, summary)


def plan_tasks(
    recipes: list[Recipe],
    env_id: str,
    seeds: int,
    n_timesteps: int | None,
    log_folder: Path,
    n_episodes: int,
    eval_freq: int | None,
    save_freq: int | None,
) -> list[Task]:
    """The tasks of a ``compare --ray``, each after those it depends on: a training task per run key that
    some seed still needs (the stages :meth:`~sb3_roundup.zoo.schedule.Scheduler.missing` lists), and a
    scoring task per trained recipe's seed.

    :raises ValueError: for an unfinished run of a key that no ``compare --ray`` started (a ``train`` may
        be running it now), as a local ``compare`` refuses it.
    """
    from sb3_roundup.zoo.ray_tasks import lock_path

    seed0 = split_seed("validation")
    scheduler = Scheduler(log_folder, eval_freq, 0, save_freq=save_freq)

    def has_score(scored: Any) -> bool:
        return stored_score(scored, "validation", seed0, n_episodes) is not None

    trainings: dict[str, Task] = {}
    scorings: list[Task] = []
    for recipe in (r for r in recipes if r.trained):
        for seed in range(seeds):
            after: list[Task] = []
            for stage, unfinished in scheduler.missing(recipe, env_id, seed, n_timesteps, has_score):
                if unfinished is not None and not lock_path(log_folder, stage.key).exists():
                    raise ValueError(
                        f"{unfinished} is this configuration's run (key {stage.key}) and has not finished, and no "
                        "compare --ray started it: if it is not training now, resume it with "
                        f"`sb3-roundup train --resume {unfinished}` (or move it away to train it on the cluster)"
                    )
                if stage.key not in trainings:
                    where = f"{recipe.algo} on {stage.env}"
                    what = f"{recipe.name} seed {seed}, stage {stage.index + 1}/{len(recipe.stages)}: {where}"
                    what += f" (resumes {unfinished.name})" if unfinished is not None else ""
                    trainings[stage.key] = Task(
                        f"train {stage.key}", "train", what, stage.key, after, recipe, seed, stage.index
                    )
                after = [trainings[stage.key]]
            what = f"{recipe.name} seed {seed}: {n_episodes} validation episodes"
            scorings.append(Task(f"score {recipe.name} seed {seed}", "score", what, None, after, recipe, seed))
    return [*trainings.values(), *scorings]


def tune_on_ray(options: RayOptions, n_workers: int, kwargs: dict[str, Any], verbose: int = 1) -> ClusterReport:
    """``n_workers`` tuning workers as Ray tasks, each :func:`~sb3_roundup.zoo.tuning.optimize` with ``kwargs``
    (its keyword arguments) against the one study in ``kwargs["storage"]``; then the study's ``trials.csv``
    and ``best.yml`` from the driver. A worker whose node dies is retried and runs only the trials it had
    not finished (:func:`~sb3_roundup.zoo.ray_tasks.take_over`).

    :raises ValueError: without a storage the nodes share, for a cluster that cannot be reached or a log
        folder some node cannot see, or when every worker failed alike (a bad setting: its error).
    :raises RunsFailed: when some workers failed (the summary names them).
    """
    import optuna

    from sb3_roundup.zoo.ray_tasks import tuning_worker
    from sb3_roundup.zoo.tuning import open_storage, summarise_study

    if n_workers < 1:
        raise ValueError(f"--n-workers={n_workers} is invalid: must be >= 1")
    if kwargs.get("storage") is None:
        raise ValueError(
            "--ray runs the tuning workers on the cluster's nodes, which must share one study: give --storage a "
            "database URL (postgresql://...) or an Optuna journal file in the shared folder (a path ending in .log)"
        )
    log_folder = Path(kwargs["log_folder"]).resolve()
    kwargs = {**kwargs, "log_folder": str(log_folder), "storage": absolute_storage(kwargs["storage"])}
    name = kwargs.get("study_name") or f"{kwargs['algo']}_{kwargs['env_id']}"
    what = f"{kwargs['algo']} on {kwargs['env_id']}: {kwargs['n_trials']} trial(s) of study {name!r}"
    tasks = [Task(f"tuning worker {k}", "tune", what) for k in range(n_workers)]
    line = (
        f"train --optimize --ray {options.address}: {n_workers} tuning worker(s) x {kwargs['n_trials']} trial(s), "
        f"{options.cpus_per_task:g} CPU(s) each, study {name!r} in {kwargs['storage']}; results folder {log_folder}"
    )
    if verbose:
        print(line, flush=True)
    summary = _summary_path(log_folder, f"tune_{name}")
    with connected(options.address) as ray, shared_folder(ray, log_folder) as folder:
        board = _board(ray)
        settings = {**folder, "lock_wait": options.lock_wait}
        for k, task in enumerate(tasks):
            task.ref = _remote(ray, tuning_worker, options, task.name).remote(kwargs, k, settings, board, task.name)
        try:
            counter = _trial_counter(kwargs, name, folder["driver"])
            run_tasks(ray, tasks, board, f"tuning {name} on Ray", verbose, counter, folder_cancel(folder))
        finally:
            write_summary(summary, f"tuning study {name!r} on the Ray cluster {options.address}", [line], tasks)
    failures = [task for task in tasks if task.state == "failed"]
    if failures and len(failures) == len(tasks) and len({task.error for task in failures}) == 1:
        raise ValueError(f"every tuning worker failed: {failures[0].error} (summary: {summary})")
    default = log_folder / kwargs["algo"] / "optuna" / name / "study.db"
    study = optuna.load_study(study_name=name, storage=open_storage(kwargs["storage"], default))
    summarise_study(study, log_folder, verbose)
    if verbose:
        print(f"summary of the cluster's tasks: {summary}", flush=True)
    if failures:
        errors = "; ".join(f"{task.name}: {task.error}" for task in failures)
        message = f"{len(failures)} of {len(tasks)} tuning workers failed ({errors}); summary: {summary}"
        raise RunsFailed(message, summary=summary)
    return ClusterReport(tasks, summary)


def absolute_storage(storage: str) -> str:
    """An Optuna storage named so that every node finds the same one: a journal file's path and a SQLite
    URL's relative path made absolute (a task's working folder is not the driver's)."""
    if "://" not in storage:
        return str(Path(storage).resolve())
    prefix = "sqlite:///"
    if storage.startswith(prefix) and not storage.startswith(prefix + "/"):
        return prefix + str(Path(storage[len(prefix) :]).resolve())
    return storage


def _trial_counter(kwargs: dict[str, Any], name: str, driver: str) -> Callable[[list[Task]], None]:
    """A poll for :func:`run_tasks`: each tuning worker's finished trials, read from the study every few
    seconds (once a worker has created it)."""
    import optuna

    from sb3_roundup.zoo.ray_tasks import worker_suffix
    from sb3_roundup.zoo.tuning import open_storage

    state: dict[str, Any] = {"last": 0.0, "study": None}

    def poll(tasks: list[Task]) -> None:
        if time.monotonic() - state["last"] < 5 * POLL:
            return
        state["last"] = time.monotonic()
        try:
            if state["study"] is None:
                default = Path(kwargs["log_folder"]) / kwargs["algo"] / "optuna" / name / "study.db"
                state["study"] = optuna.load_study(study_name=name, storage=open_storage(kwargs["storage"], default))
            trials = state["study"].get_trials(deepcopy=False)
        except Exception:  # noqa: BLE001 - not created yet, or briefly unreadable: the next poll tries again
            return
        for k, task in enumerate(tasks):
            suffix = worker_suffix(driver, k)
            mine = [t for t in trials if str(t.user_attrs.get("worker", "")).endswith(suffix)]
            task.steps, task.target = sum(t.state.is_finished() for t in mine), kwargs["n_trials"]

    return poll
