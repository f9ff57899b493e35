"""``sb3-roundup compare``: recipes x seeds on the same episodes of one split, the paper's Table 3 row
(mean and 95% interval over seeds) and its Figs. 12-13 (team reward and success over training, mean
line and interval band per recipe).

Recipes come from the registry (``sb3_roundup.zoo.recipes``): a plain algorithm, a variant, a
curriculum, a 4v1 model played through a view, or a controller. On the **validation** split
(default) each seed's run is found by its key or trained (``sb3_roundup.zoo.schedule``) and scored
on validation episodes, the score kept in the run (``sb3_roundup.zoo.scores``). On the **test**
split nothing is trained and each finished recipe is scored once, every seed on the test episodes
(``sb3_roundup.zoo.testset``). A recipe's figure is its mean over seeds with a bootstrap interval,
shown with :data:`~sb3_roundup.protocol.MIN_SEEDS` seeds or more; a controller's is its success
over the episodes with a Wilson interval (a dashed line in the success figure). Each trained
recipe's row also has its mean success over the training-time evaluations (the area under its Fig.
13 curve): how early it learns, which the final score cannot show once every learner solves a preset.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_roundup.atomic import atomic_file
from sb3_roundup.env.config import make_config
from sb3_roundup.env.scripted import ScriptedController
from sb3_roundup.evaluation import JointPolicy, random_policy, run_episodes
from sb3_roundup.protocol import MIN_SEEDS, TEST_EPISODES, TEST_SEED, split_seed
from sb3_roundup.zoo.intervals import mean_interval
from sb3_roundup.zoo.plotting import learning_curve, plot_curves
from sb3_roundup.zoo.recipes import Recipe, get_recipe
from sb3_roundup.zoo.schedule import Scheduler, plan
from sb3_roundup.zoo.scores import stored_score, validation_score
from sb3_roundup.zoo.testset import check_same_runs, read_record, score_controller, score_recipe, split_record_path
from sb3_roundup.zoo.train import run_folder_for

if TYPE_CHECKING:
    from sb3_roundup.zoo.ray_executor import RayOptions


@dataclass
class RecipeResult:
    """One recipe's results: one entry per training seed (a single one for a controller)."""

    recipe: Recipe
    success: list[float] = field(default_factory=list)
    team_reward: list[float] = field(default_factory=list)
    runs: list[str] = field(default_factory=list)
    run_keys: list[str] = field(default_factory=list)
    curves: list[dict[str, np.ndarray]] = field(default_factory=list)  # per seed: plotting.learning_curve
    interval: tuple[float, float, float] | None = None  # a controller's (Wilson) or a test record's success
    curve_env: str | None = None  # where the curves were trained (a 4v1-view recipe: roundup-4v1)

    @property
    def name(self) -> str:
        return self.recipe.name


def controller_policy(name: str, preset: str) -> JointPolicy:
    """The built-in controller ``name`` on ``preset``."""
    return ScriptedController(make_config(preset)) if name == "scripted" else random_policy(0)


def compare(
    names: list[str],
    env_id: str,
    seeds: int,
    n_timesteps: int | None,
    log_folder: str | Path = "logs",
    n_episodes: int = 100,
    eval_freq: int | None = None,
    verbose: int = 1,
    split: str = "validation",
    test_episodes: int = TEST_EPISODES,
    save_freq: int | None = None,
    cluster: RayOptions | None = None,
) -> tuple[Path, list[RecipeResult]]:
    """Score recipes on ``env_id``, write the table and figures into ``<log_folder>/compare/<env>_<N>``.

    :param seeds: training seeds 0 .. seeds - 1 of each trained recipe.
    :param n_timesteps: the budget in agent-steps on ``env_id`` (default: each hyperparameter file's).
    :param n_episodes: validation episodes per seed (the test split plays ``test_episodes``).
    :param eval_freq: agent-steps between the training-time evaluations of new runs (default: a tenth
        of each stage's budget).
    :param save_freq: agent-steps between the checkpoints of new runs (default: ``train``'s): the most a
        run resumed after a kill or a lost node loses.
    :param cluster: train and score what is missing as tasks on a Ray cluster
        (:mod:`sb3_roundup.zoo.ray_executor`) instead of here; the table is then written without the
        seeds whose tasks failed, and :class:`~sb3_roundup.zoo.ray_executor.RunsFailed` says which.
    """
    split_seed(split)  # an unknown split fails here, naming the allowed ones
    if seeds < 1 or n_episodes < 1 or test_episodes < 1:
        raise ValueError(f"--seeds={seeds} and --n-episodes={n_episodes} must be >= 1")
    recipes = [get_recipe(name) for name in names]
    for recipe in recipes:
        recipe.check_preset(env_id)
    log_folder = Path(log_folder)
    report = None
    if cluster is not None:
        if split != "validation":
            raise ValueError(
                f"--ray trains and scores the validation split's runs on a cluster; --split {split} trains nothing and "
                "scores each recipe once, here: run it without --ray"
            )
        from sb3_roundup.zoo.ray_executor import compare_on_ray

        settings = (n_episodes, eval_freq, save_freq)
        report = compare_on_ray(recipes, env_id, seeds, n_timesteps, log_folder, *settings, cluster, verbose)
    training = split == "validation" and report is None  # (after a cluster run everything is there, or failed)
    scheduler = Scheduler(log_folder, eval_freq, verbose, allow_training=training, save_freq=save_freq)
    failed = report.failed_seeds() if report is not None else set()
    results = []
    for recipe in recipes:
        if split == "test":
            results.append(_test(recipe, env_id, seeds, n_timesteps, log_folder, scheduler, test_episodes, verbose))
            continue
        kept = [seed for seed in range(seeds) if (recipe.name, seed) not in failed]
        if kept or not recipe.trained:
            results.append(_validation(recipe, env_id, kept, n_timesteps, scheduler, n_episodes, verbose))
    out = run_folder_for(log_folder, "compare", env_id)
    episodes = test_episodes if split == "test" else n_episodes
    _write_table(out, env_id, results, split, episodes)
    _write_figures(out, env_id, results)
    if report is not None and report.failures():
        from sb3_roundup.zoo.ray_executor import RunsFailed

        failures = report.failures()
        shown = "; ".join(f"{task.name} ({task.what}): {task.error}" for task in failures[:3])
        left_out = ", ".join(f"{name} seed {seed}" for name, seed in sorted(failed))
        raise RunsFailed(
            f"{len(failures)} cluster task(s) failed ({shown}{'; ...' if len(failures) > 3 else ''}); the table in {out} "
            f"leaves out {left_out}; every error is in {report.summary}",
            out,
            results,
            report.summary,
        )
    return out, results


def _validation(
    recipe: Recipe, env_id: str, seeds: list[int], n_timesteps: int | None, scheduler: Scheduler, n_episodes: int, verbose: int
) -> RecipeResult:
    seed0, result = split_seed("validation"), RecipeResult(recipe)
    if not recipe.trained:
        stats = run_episodes(make_config(env_id), controller_policy(recipe.name, env_id), n_episodes, seed=seed0)
        summary = stats.summary()
        result.success, result.team_reward = [summary["success_rate"]], [summary["mean_team_reward"]]
        result.interval = (summary["success_rate"], *summary["success_ci95"])
        return result
    for seed in seeds:
        scored = scheduler.scored(
            recipe, env_id, seed, n_timesteps, lambda s: stored_score(s, "validation", seed0, n_episodes) is not None
        )
        record = validation_score(scored, "validation", seed0, n_episodes)
        result.success.append(record["success_rate"])
        result.team_reward.append(record["team_reward"])
        result.runs.append(str(scored.run))
        result.run_keys.append(scored.run_key)
        result.curves.append(learning_curve(scored.run))
        if verbose:
            print(f"{recipe.name} seed {seed}: success {record['success_rate']:.2f} on {n_episodes} validation episodes")
    result.curve_env = recipe.stage_env(len(recipe.stages) - 1, env_id)
    return result


def _test(
    recipe: Recipe,
    env_id: str,
    seeds: int,
    n_timesteps: int | None,
    log_folder: Path,
    scheduler: Scheduler,
    episodes: int,
    verbose: int,
) -> RecipeResult:
    path, result = split_record_path(log_folder, env_id, recipe.name), RecipeResult(recipe)
    record = read_record(path)
    if not recipe.trained:
        if record is None:
            record = score_controller(path, recipe.name, env_id, controller_policy(recipe.name, env_id), episodes)
        result.success, result.team_reward = [record["success"][0]], [record["team_reward"][0]]
        result.interval = tuple(record["success"])
        return result
    if record is not None:
        keys = {seed: plan(recipe, env_id, seed, n_timesteps)[-1].key for seed in range(seeds)}
        models = {int(e["seed"]): Path(e["run"]) / e["model"] for e in record["seeds"] if int(e["seed"]) in keys}
        check_same_runs(path, record, keys, models)
        if verbose:
            print(f"{recipe.name}: the test record {path} (scored at {record['commit']}, {record['date']}), read back")
    else:
        scored = {seed: scheduler.scored(recipe, env_id, seed, n_timesteps, lambda s: False) for seed in range(seeds)}
        record = score_recipe(path, recipe.name, env_id, scored, episodes, verbose)
    for entry in record["seeds"]:
        result.success.append(entry["success_rate"])
        result.team_reward.append(entry["team_reward"])
        result.runs.append(entry["run"])
        result.run_keys.append(entry["run_key"])
        if (Path(entry["run"]) / "evaluations.npz").exists():
            result.curves.append(learning_curve(Path(entry["run"])))
    result.interval = tuple(record["success"]) if record["interval"] else None
    result.curve_env = recipe.stage_env(len(recipe.stages) - 1, env_id)
    return result


def success_over_training(curve: dict[str, np.ndarray]) -> float:
    """A run's mean success over its training-time evaluations: the area under its success curve
    (trapezoids, from the first evaluation to the last) over the steps it spans."""
    steps, success = curve["timesteps"].astype(float), curve["success"].astype(float)
    if len(steps) < 2:
        return float(success.mean())
    area = ((success[1:] + success[:-1]) / 2 * np.diff(steps)).sum()
    return float(area / (steps[-1] - steps[0]))


def _seeds_interval(values: list[float]) -> tuple[float, float | None, float | None]:
    """Mean over seeds with its interval, or no interval with fewer than MIN_SEEDS seeds."""
    if len(values) < MIN_SEEDS:
        return float(np.mean(values)), None, None
    return mean_interval(values)


def table_rows(results: list[RecipeResult]) -> list[dict[str, Any]]:
    rows = []
    for r in results:
        row: dict[str, Any] = {"algo": r.name, "description": r.recipe.description, "seeds": len(r.success)}
        if not r.recipe.trained:
            row["success"] = r.interval
            row["team_reward"] = (r.team_reward[0], r.team_reward[0], r.team_reward[0])
            row["success_over_training"] = None
        else:
            row["success"], row["team_reward"] = _seeds_interval(r.success), _seeds_interval(r.team_reward)
            over = [success_over_training(c) for c in r.curves]
            row["success_over_training"] = _seeds_interval(over) if over else None
            row["trained_on"] = r.curve_env
        rows.append(row | {"per_seed": r.success, "run_keys": r.run_keys})
    return rows


def _shown(interval: tuple | None, digits: int, seeds: int) -> str:
    if interval is None:
        return ""
    mean, low, high = interval
    if low == high == mean:  # a controller's team reward: one number
        return f"{mean:.{digits}f}"
    if low is None:
        return f"{mean:.{digits}f} ({seeds} seed{'s' * (seeds != 1)}, no interval)"
    return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def _write_table(out: Path, env_id: str, results: list[RecipeResult], split: str, n_episodes: int) -> None:
    rows = table_rows(results)
    seed0 = TEST_SEED if split == "test" else split_seed(split)
    lines = [
        f"{split.capitalize()} split on {env_id}: {n_episodes} episodes per seed (episode k seeded with {seed0} + k); "
        f"mean over training seeds with its 95% bootstrap interval (shown with {MIN_SEEDS} seeds or more; "
        "controllers: over episodes, Wilson interval). Success over training: each seed's mean success over its "
        "training-time evaluations (the area under Fig. 13's curve), on the env it trained on.",
        "",
        "| recipe | what it is | seeds | success [95% CI] | team reward [95% CI] | success over training [95% CI] "
        "| success per seed |",
        "|---|---|---:|---:|---:|---:|---|",
    ]
    for row in rows:
        per_seed = " / ".join(f"{v:.2f}" for v in row["per_seed"])
        seeds = row["seeds"]
        success, reward = _shown(row["success"], 2, seeds), _shown(row["team_reward"], 1, seeds)
        over = _shown(row["success_over_training"], 2, seeds)
        if over and row.get("trained_on") not in (None, env_id):
            over += f" (on {row['trained_on']})"
        lines.append(f"| {row['algo']} | {row['description']} | {seeds} | {success} | {reward} | {over} | {per_seed} |")
    with atomic_file(out / "table.md", mode="w") as file:
        file.write("\n".join(lines) + "\n")
    with atomic_file(out / "results.json", mode="w") as file:
        json.dump(
            {
                "env": env_id,
                "split": split,
                "seed": seed0,
                "episodes": n_episodes,
                "rows": rows,
                "runs": {r.name: r.runs for r in results},
            },
            file,
            indent=2,
        )
    print("\n".join(lines))


def _curve_label(result: RecipeResult, env_id: str) -> str:
    """A recipe's name in the figures, with the preset its curves were trained on where that is another."""
    return result.name if result.curve_env in (None, env_id) else f"{result.name} (trained on {result.curve_env})"


def _write_figures(out: Path, env_id: str, results: list[RecipeResult]) -> None:
    trained = {_curve_label(r, env_id): r.curves for r in results if r.curves}
    if not trained:
        return
    controllers = {r.name: r.success[0] for r in results if not r.recipe.trained}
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
    written = [out / "table.md", out / "fig12_team_reward.png", out / "fig13_success.png"]
    # Over wall time too, for the recipes whose every run kept a training log.
    timed = {label: curves for label, curves in trained.items() if all(np.isfinite(c["wall_seconds"]).all() for c in curves)}
    if timed:
        written.append(out / "fig13_success_wall_time.png")
        plot_curves(
            written[-1],
            timed,
            "success",
            "success rate (training-time evaluations)",
            f"Fig. 13 over wall time, {env_id} (a curriculum: its last stage's)",
            lines=controllers,
            x="wall_seconds",
        )
    n_targets = make_config(env_id).n_targets
    # Two targets: the mean number rounded up shows progress before both are caught in one episode.
    caught = {
        _curve_label(r, env_id): r.curves
        for r in results
        if r.curves
        and make_config(r.curve_env or env_id).n_targets == n_targets
        and all(np.isfinite(c["targets_caught"]).all() for c in r.curves)
    }
    if n_targets > 1 and caught:
        written.append(out / "fig13_targets_caught.png")
        plot_curves(
            written[-1],
            caught,
            "targets_caught",
            f"targets rounded up per episode (of {n_targets})",
            f"targets rounded up over training, {env_id}",
        )
    print(f"wrote {', '.join(map(str, written))}")
