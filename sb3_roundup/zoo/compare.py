"""``sb3-roundup compare`` and ``plot``: several algorithms x seeds on the same held-out episodes, the
paper's Table 3 row (mean and 95% interval over seeds) and its Figs. 12-13 (team reward and success
over training, mean line and interval band per algorithm).

Intervals over seeds are percentile bootstrap intervals of the mean (``scipy.stats.bootstrap``, 10,000
resamples, fixed seed). rliable, which rl-zoo's ``--rliable`` plots use, computes the same stratified
bootstrap, but its release pins ``arch < 8``, and arch 7 does not import with pandas 3.
A built-in controller (``scripted``, ``random``) has no training seeds: its row is its success over
the episodes, with a Wilson interval, and a dashed line in the success figure.

Besides the final model's held-out success, each trained algorithm's row has its mean success
over the training-time evaluations (the area under its Fig. 13 curve over the steps the curve
spans): how early it learns, which the final score cannot show once every learner solves a preset.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import stats as scipy_stats

from sb3_roundup.atomic import atomic_file, atomic_path
from sb3_roundup.env.config import make_config
from sb3_roundup.evaluation import HELDOUT_SEED, model_policy, random_policy, run_episodes
from sb3_roundup.zoo.algos import ALGOS, VARIANTS
from sb3_roundup.zoo.averaging import average_actor, averaged_model_path, checkpoints_from
from sb3_roundup.zoo.callbacks import read_latest
from sb3_roundup.zoo.curriculum import CURRICULA, Curriculum, stage_budgets
from sb3_roundup.zoo.models import load_for_scenario, run_folders
from sb3_roundup.zoo.train import TrainArgs, read_sessions, run_folder_for, train

#: A run's held-out score, kept in its folder (:func:`heldout_score`).
HELDOUT_RECORD = "heldout.json"
CONTROLLERS = ("scripted", "random")


@dataclass
class AlgoResult:
    """One algorithm's held-out results: one row per training seed (a single row for a controller)."""

    algo: str
    success: list[float] = field(default_factory=list)
    team_reward: list[float] = field(default_factory=list)
    runs: list[str] = field(default_factory=list)
    curves: list[dict[str, np.ndarray]] = field(default_factory=list)  # per seed: timesteps, success, team_reward
    controller_summary: dict[str, Any] | None = None  # a controller's EpisodeStats.summary()


def mean_interval(values: list[float] | np.ndarray, seed: int = 0) -> tuple[float, float, float]:
    """Mean and its 95% percentile-bootstrap interval (a single value is its own interval)."""
    values = np.asarray(values, dtype=float)
    mean = float(values.mean())
    if len(values) < 2 or np.all(values == values[0]):
        return mean, mean, mean
    result = scipy_stats.bootstrap(
        (values,), np.mean, n_resamples=10_000, confidence_level=0.95, method="percentile", random_state=seed
    )
    return mean, float(result.confidence_interval.low), float(result.confidence_interval.high)


def finished_run(*args: Any, with_model: bool = False, **kwargs: Any) -> Path | None:
    """The first of :func:`finished_runs` (by run number), to reuse: by default one that kept its
    final model or its held-out record, with ``with_model`` only one whose final model is still
    there (one a later stage starts from)."""
    return next(finished_runs(*args, keeps="model" if with_model else "record", **kwargs), None)


def finished_runs(
    log_folder: Path,
    algo: str,
    env_id: str,
    seed: int,
    n_timesteps: int | None,
    hyperparams: dict[str, Any] | None = None,
    init_actor: Path | None = None,
    env_kwargs: dict[str, Any] | None = None,
    continued_from: Path | None = None,
    keeps: str = "record",
    checkpoints_after: int | None = None,
) -> Iterator[Path]:
    """The finished runs (by run number) of the same configuration: algo, env, seed, budget, the
    same ``-params`` overrides, ``--init-actor`` and ``--env-kwargs``, by default none, and by default
    not a ``--trained-agent`` run, or one that continued a model of the run folder ``continued_from``.

    :param keeps: what a run must still hold: ``"model"`` (its final model), ``"record"`` (its final
        model or its held-out record) or ``"nothing"`` (a finished run, whatever it kept: a stage
        whose later stage is what a comparison reads).
    :param checkpoints_after: only a run that also kept two checkpoints or more from this many
        agent-steps on (one whose actor a later stage averages)."""
    if keeps not in ("model", "record", "nothing"):
        raise ValueError(f"keeps={keeps!r} is invalid: must be 'model', 'record' or 'nothing'")
    for _, run in sorted(run_folders(log_folder, algo, env_id).items()):
        args_file, record = run / env_id / "args.yml", run / HELDOUT_RECORD
        kept = keeps == "nothing" or (run / f"{env_id}.zip").exists() or (keeps == "record" and record.exists())
        if not kept or not args_file.exists():
            continue
        args = yaml.safe_load(args_file.read_text())
        if not record.exists() and _stopped_early(run / env_id / "sessions.yml", args["n_timesteps"]):
            continue  # a Ctrl-C also writes the model: resume it (train --resume) rather than reuse it
        same = (
            args["seed"] == seed
            and (args["hyperparams"] or {}) == (hyperparams or {})
            and (args["env_kwargs"] or {}) == (env_kwargs or {})
            and _inside(args["trained_agent"], continued_from)
            and _same_file(args.get("init_actor"), init_actor)
            and (n_timesteps is None or args["n_timesteps"] == n_timesteps)
        )
        # The checkpoints last: it lists a folder.
        if same and (checkpoints_after is None or len(checkpoints_from(run, checkpoints_after)) >= 2):
            yield run


def _stopped_early(sessions_file: Path, n_timesteps: int) -> bool:
    """Whether ``sessions.yml`` says the run stopped before training its ``n_timesteps`` (on top of
    the steps its model began with); a run from before the file existed counts as finished."""
    sessions = read_sessions(sessions_file)
    return bool(sessions) and sessions[-1]["steps_to"] < sessions[0]["steps_from"] + n_timesteps


def _same_file(given: str | None, wanted: Path | None) -> bool:
    if given is None or wanted is None:
        return given is None and wanted is None
    return Path(given).resolve() == wanted.resolve()


def _inside(model: str | None, run: Path | None) -> bool:
    """Whether ``model`` (a ``--trained-agent`` path) is a model of the run folder ``run`` (both ``None``: yes)."""
    if model is None or run is None:
        return model is None and run is None
    return Path(model).resolve().is_relative_to(run.resolve())


def _model_digest(model_file: Path) -> str:
    return hashlib.sha256(model_file.read_bytes()).hexdigest()


def record_is_current(record: dict[str, Any], record_file: Path, model_file: Path) -> bool:
    """Whether a held-out record scores the model now in ``model_file`` (or the model is gone).

    A record names its model by content (``model_sha256``), so a copied, restored or retrained model
    is told apart whatever its file's time; a record from before it did falls back to the file times
    (no newer model than the record)."""
    if not model_file.exists():
        return True
    if "model_sha256" in record:
        return record["model_sha256"] == _model_digest(model_file)
    return model_file.stat().st_mtime <= record_file.stat().st_mtime


def heldout_score(run: Path, algo: str, env_id: str, n_episodes: int) -> tuple[float, float]:
    """Success rate and mean team reward of a run's final model on the held-out episodes.

    The score is kept in ``<run>/heldout.json``, with every episode's outcome, and read from there
    while it is for the same episodes and the same model (:func:`record_is_current`); so a
    comparison can be redone from run folders kept without their models (``docs/results.md``)."""
    record_file, model_file = run / HELDOUT_RECORD, run / f"{env_id}.zip"
    if record_file.exists():
        record = json.loads(record_file.read_text())
        same_episodes = record["episodes"] == n_episodes and record["seed"] == HELDOUT_SEED
        if same_episodes and record_is_current(record, record_file, model_file):
            return record["success_rate"], record["team_reward"]
    if not model_file.exists():
        raise ValueError(f"{run} has neither its model {model_file.name} nor a held-out record for {n_episodes} episodes")
    model = load_for_scenario(algo, model_file, env_id)
    episodes = run_episodes(make_config(env_id), model_policy(model), n_episodes, seed=HELDOUT_SEED)
    record = {
        "episodes": n_episodes,
        "seed": HELDOUT_SEED,
        "model_sha256": _model_digest(model_file),
        "success_rate": episodes.success_rate,
        "team_reward": float(episodes.team_reward.mean()),
        "successes": episodes.success.astype(int).tolist(),
        "team_rewards": [round(float(r), 3) for r in episodes.team_reward],
    }
    with atomic_file(record_file, mode="w") as file:
        json.dump(record, file)
    return record["success_rate"], record["team_reward"]


def learning_curve(run: Path) -> dict[str, np.ndarray]:
    with np.load(run / "evaluations.npz") as data:
        return {
            "timesteps": data["timesteps"],
            "success": data["successes"].mean(axis=-1),
            "team_reward": data["team_rewards"].mean(axis=-1),
        }


def compare(
    algos: list[str],
    env_id: str,
    seeds: int,
    n_timesteps: int | None,
    log_folder: str | Path = "logs",
    n_episodes: int = 100,
    eval_freq: int | None = None,
    verbose: int = 1,
) -> tuple[Path, list[AlgoResult]]:
    """Train what is missing, evaluate every seed on the same held-out episodes, write the table and figures.

    :param seeds: training seeds 0 .. seeds - 1 for each trained algorithm.
    :param n_timesteps: training budget in agent-steps (default: each hyperparameter file's).
    :param eval_freq: agent-steps between the training-time evaluations that make the curves
        (default: a tenth of the budget).
    :return: the output folder ``<log_folder>/compare/<env>_<N>`` and the results.
    """
    unknown = sorted(set(algos) - set(ALGOS) - set(VARIANTS) - set(CURRICULA) - set(CONTROLLERS))
    if unknown:
        raise ValueError(
            f"unknown algorithm(s) {unknown}; allowed: {sorted(ALGOS)}, the variants {sorted(VARIANTS)}, "
            f"the curricula {sorted(CURRICULA)} and the controllers {list(CONTROLLERS)}"
        )
    if seeds < 1 or n_episodes < 1:
        raise ValueError(f"--seeds={seeds} and -n-episodes={n_episodes} must be >= 1")
    log_folder = Path(log_folder)
    config = make_config(env_id)
    results = []
    for name in algos:
        result = AlgoResult(name)
        algo, overrides = VARIANTS.get(name, (CURRICULA[name].algo if name in CURRICULA else name, {}))
        if name in CONTROLLERS:
            from sb3_roundup.env.scripted import ScriptedController

            policy = ScriptedController(config) if name == "scripted" else random_policy(0)
            episodes = run_episodes(config, policy, n_episodes, seed=HELDOUT_SEED)
            result.success, result.team_reward = [episodes.success_rate], [float(episodes.team_reward.mean())]
            result.controller_summary = episodes.summary()
            results.append(result)
            continue
        for seed in range(seeds):
            if name in CURRICULA:
                run = _curriculum_run(CURRICULA[name], log_folder, env_id, seed, n_timesteps, eval_freq, verbose)
            else:
                run = _plain_run(log_folder, algo, env_id, seed, n_timesteps, overrides, eval_freq, verbose)
            success, team_reward = heldout_score(run, algo, env_id, n_episodes)
            result.success.append(success)
            result.team_reward.append(team_reward)
            result.runs.append(str(run))
            result.curves.append(learning_curve(run))
            if verbose:
                print(f"{name} seed {seed}: success {success:.2f} on {n_episodes} held-out episodes")
        results.append(result)
    out = run_folder_for(log_folder, "compare", env_id)
    _write_table(out, env_id, results, n_episodes)
    _write_figures(out, env_id, results)
    return out, results


def _plain_run(
    log_folder: Path,
    algo: str,
    env_id: str,
    seed: int,
    n_timesteps: int | None,
    overrides: dict[str, Any],
    eval_freq: int | None,
    verbose: int,
) -> Path:
    """The run folder of ``algo`` (with ``overrides``) for ``seed``, trained if there is none yet."""
    run = finished_run(log_folder, algo, env_id, seed, n_timesteps, overrides)
    if run is not None:
        if verbose:
            print(f"reusing {run}")
        return run
    frequency = eval_freq if eval_freq is not None else max(1, (n_timesteps or 1_000_000) // 10)
    args = TrainArgs(
        algo,
        env_id,
        n_timesteps=n_timesteps,
        seed=seed,
        hyperparams=dict(overrides),
        log_folder=str(log_folder),
        eval_freq=frequency,
        verbose=verbose,
    )
    return train(args)


def _curriculum_run(
    curriculum: Curriculum,
    log_folder: Path,
    env_id: str,
    seed: int,
    n_timesteps: int | None,
    eval_freq: int | None,
    verbose: int,
) -> Path:
    """The last stage's run folder of ``curriculum`` for ``seed``, training whichever stage is missing."""
    budgets = stage_budgets(curriculum, env_id, n_timesteps)
    algo, stage_two, rehearsal = curriculum.algo, curriculum.stage_two_hyperparams(), curriculum.rehearsal or {}

    def stage(env: str, steps: int, reused: Path | None, **args: Any) -> Path:
        if reused is not None:
            if verbose:
                print(f"reusing {reused} ({steps:,} agent-steps on {env})")
            return reused
        # Stage 1 is evaluated four times; the preset's stages as asked (default: ten times).
        frequency = max(1, steps // 4) if env != env_id else eval_freq if eval_freq is not None else max(1, steps // 10)
        return train(TrainArgs(algo, env, steps, seed, str(log_folder), eval_freq=frequency, verbose=verbose, **args))

    stage_one, first_kwargs = curriculum.stage_one_hyperparams(), curriculum.first_env_kwargs or {}
    average_from = round(budgets[0] * curriculum.average_from) if curriculum.average_from > 0 else None
    found = finished_run(
        log_folder,
        algo,
        curriculum.first_env,
        seed,
        budgets[0],
        stage_one,
        env_kwargs=first_kwargs,
        with_model=True,
        checkpoints_after=average_from,
    )
    if found is None:
        recorded = _recorded_last_stage(curriculum, log_folder, env_id, seed, budgets, average_from)
        if recorded is not None:
            if verbose:
                print(f"reusing {recorded} (held-out record; its stage 1 kept no model)")
            return recorded
    # With averaging, stage 1 keeps 16 checkpoints (every 100k agent-steps of roundup-4v1's 1.6M).
    saves = {"save_freq": max(1, budgets[0] // 16)} if average_from is not None else {}
    first = stage(curriculum.first_env, budgets[0], found, hyperparams=stage_one, env_kwargs=dict(first_kwargs), **saves)
    init_actor = first / f"{curriculum.first_env}.zip"
    if average_from is not None:
        init_actor = average_actor(first, algo, curriculum.first_env, average_from)
    found = finished_run(log_folder, algo, env_id, seed, budgets[1], stage_two, init_actor, rehearsal)
    second = stage(env_id, budgets[1], found, hyperparams=stage_two, init_actor=str(init_actor), env_kwargs=dict(rehearsal))
    if curriculum.rehearsal is None:
        return second
    found = finished_run(log_folder, algo, env_id, seed, budgets[2], continued_from=second)
    if found is not None:
        return stage(env_id, budgets[2], found)
    latest = read_latest(second / "checkpoints")
    if latest is None:
        raise ValueError(f"{second} has no checkpoint (checkpoints/latest.yml) for its last stage to continue")
    return stage(env_id, budgets[2], None, trained_agent=str(second / "checkpoints" / latest["model"]))


def _recorded_last_stage(
    curriculum: Curriculum, log_folder: Path, env_id: str, seed: int, budgets: list[int], average_from: int | None
) -> Path | None:
    """The last stage of ``curriculum`` for ``seed``, from a stage 1 whose model and checkpoints are
    gone (``results/`` keeps run folders without them): a comparison is then redone from the last
    stage's held-out record, which names the actor it started from, rather than trained again."""
    algo, first_env = curriculum.algo, curriculum.first_env
    stage_one, first_kwargs = curriculum.stage_one_hyperparams(), curriculum.first_env_kwargs or {}
    for first in finished_runs(
        log_folder, algo, first_env, seed, budgets[0], stage_one, env_kwargs=first_kwargs, keeps="nothing"
    ):
        init_actor = (
            first / f"{first_env}.zip" if average_from is None else averaged_model_path(first, first_env, average_from)
        )
        second = finished_run(
            log_folder, algo, env_id, seed, budgets[1], curriculum.stage_two_hyperparams(), init_actor, curriculum.rehearsal
        )
        if second is not None and curriculum.rehearsal is None:
            return second
        third = None if second is None else finished_run(log_folder, algo, env_id, seed, budgets[2], continued_from=second)
        if third is not None:
            return third
    return None


def success_over_training(curve: dict[str, np.ndarray]) -> float:
    """A run's mean success over its training-time evaluations: the area under its success curve
    (trapezoids, from the first evaluation to the last) over the steps it spans."""
    steps, success = curve["timesteps"].astype(float), curve["success"].astype(float)
    if len(steps) < 2:
        return float(success.mean())
    area = ((success[1:] + success[:-1]) / 2 * np.diff(steps)).sum()
    return float(area / (steps[-1] - steps[0]))


def table_rows(results: list[AlgoResult]) -> list[dict[str, Any]]:
    rows = []
    for r in results:
        row: dict[str, Any] = {"algo": r.algo, "seeds": len(r.success)}
        if r.controller_summary is not None:
            row["success"] = (r.success[0], *r.controller_summary["success_ci95"])
            row["team_reward"] = (r.team_reward[0], r.team_reward[0], r.team_reward[0])
            row["success_over_training"] = None
        else:
            row["success"], row["team_reward"] = mean_interval(r.success), mean_interval(r.team_reward)
            row["success_over_training"] = mean_interval([success_over_training(c) for c in r.curves])
        rows.append(row | {"per_seed": r.success})
    return rows


def _write_table(out: Path, env_id: str, results: list[AlgoResult], n_episodes: int) -> None:
    rows = table_rows(results)
    lines = [
        f"Held-out evaluation on {env_id}: {n_episodes} episodes per seed (episode k seeded with {HELDOUT_SEED} + k); "
        "mean over training seeds with its 95% bootstrap interval (controllers: over episodes, Wilson interval). "
        "Success over training: each seed's mean success over its training-time evaluations (the area under "
        "Fig. 13's curve over the steps it spans).",
        "",
        "| algorithm | seeds | success [95% CI] | team reward [95% CI] | success over training [95% CI] | success per seed |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for row in rows:
        s, t, a = row["success"], row["team_reward"], row["success_over_training"]
        per_seed = " / ".join(f"{v:.2f}" for v in row["per_seed"])
        success, reward = f"{s[0]:.2f} [{s[1]:.2f}, {s[2]:.2f}]", f"{t[0]:.1f} [{t[1]:.1f}, {t[2]:.1f}]"
        over_training = "" if a is None else f"{a[0]:.2f} [{a[1]:.2f}, {a[2]:.2f}]"
        lines.append(f"| {row['algo']} | {row['seeds']} | {success} | {reward} | {over_training} | {per_seed} |")
    with atomic_file(out / "table.md", mode="w") as file:
        file.write("\n".join(lines) + "\n")
    with atomic_file(out / "results.json", mode="w") as file:
        json.dump(
            {
                "env": env_id,
                "episodes": n_episodes,
                "heldout_seed": HELDOUT_SEED,
                "rows": rows,
                "runs": {r.algo: r.runs for r in results},
            },
            file,
            indent=2,
        )
    print("\n".join(lines))


def _band(curves: list[dict[str, np.ndarray]], key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95% interval over seeds at the evaluation steps every seed shares."""
    common = curves[0]["timesteps"]
    for c in curves[1:]:
        common = np.intersect1d(common, c["timesteps"])
    values = np.stack([c[key][np.searchsorted(c["timesteps"], common)] for c in curves])  # (seeds, points)
    bands = np.array([mean_interval(values[:, j]) for j in range(len(common))]).reshape(-1, 3)
    return common, bands[:, 0], bands[:, 1], bands[:, 2]


def plot_curves(
    path: Path,
    series: dict[str, list[dict[str, np.ndarray]]],
    key: str,
    ylabel: str,
    title: str,
    lines: dict[str, float] | None = None,
) -> Path:
    """One mean line and interval band per entry of ``series`` (label -> per-seed curves), as a PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for label, curves in series.items():
        steps, mean, low, high = _band(curves, key)
        ax.plot(steps, mean, marker="o", markersize=3, label=f"{label} ({len(curves)} seed{'s' * (len(curves) > 1)})")
        ax.fill_between(steps, low, high, alpha=0.2)
    for label, value in (lines or {}).items():
        ax.axhline(value, linestyle="--", color="grey", linewidth=1)
        ax.annotate(label, (0.01, value), xycoords=("axes fraction", "data"), fontsize=8, va="bottom", color="grey")
    ax.set_xlabel("agent-steps")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path


def _write_figures(out: Path, env_id: str, results: list[AlgoResult]) -> None:
    trained = {r.algo: r.curves for r in results if r.curves}
    if not trained:
        return
    controllers = {r.algo: r.success[0] for r in results if r.algo in CONTROLLERS}
    plot_curves(
        out / "fig12_team_reward.png",
        trained,
        "team_reward",
        "team reward (training-time evaluations)",
        f"Fig. 12: team reward over training, {env_id}",
    )
    plot_curves(
        out / "fig13_success.png",
        trained,
        "success",
        "success rate (training-time evaluations)",
        f"Fig. 13: success rate over training, {env_id}",
        lines=controllers,
    )
    print(f"wrote {out / 'table.md'}, {out / 'fig12_team_reward.png'}, {out / 'fig13_success.png'}")


def plot_paths(out: str | Path) -> tuple[Path, Path]:
    """The two files ``plot`` writes for ``out``: ``<stem>_success.png`` and ``<stem>_team_reward.png``."""
    out = Path(out)
    return out.with_name(f"{out.stem}_success{out.suffix}"), out.with_name(f"{out.stem}_team_reward{out.suffix}")


def plot_runs(runs: list[str | Path], out: str | Path) -> tuple[Path, Path]:
    """Learning curves of any runs (success and team reward over training), one line per run."""
    folders = [Path(r) for r in runs]
    for run in folders:
        if not (run / "evaluations.npz").exists():
            raise ValueError(f"{run} has no evaluations.npz: not a run folder, or no evaluation yet")
    unique_names = len({r.name for r in folders}) == len(folders)
    series = {(run.name if unique_names else str(run)): [learning_curve(run)] for run in folders}
    success, reward = plot_paths(out)
    plot_curves(success, series, "success", "success rate", "success over training")
    plot_curves(reward, series, "team_reward", "team reward", "team reward over training")
    return success, reward
