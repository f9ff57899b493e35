"""The models shipped with the package: loading them, shipping a run as one, and their cards.

``zoo/models/<algo>/<env>/`` holds ``model.zip`` (no replay buffer), ``config.yml``,
``evaluation.json`` (its evaluation), ``learning_curve.png`` and a card ``README.md``
(``sb3_roundup.zoo.paths`` finds them). A model trained on a smaller preset and played on ``<env>``
through an observation view has ``view:`` at the top of its ``config.yml``: loading, evaluating,
playing and the card all go through that view.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from sb3_roundup.atomic import atomic_file
from sb3_roundup.env.config import make_config
from sb3_roundup.env.views import ViewedVecEnv, parse_view, view_name
from sb3_roundup.evaluation import run_episodes
from sb3_roundup.protocol import LEGACY_CARD_SEED
from sb3_roundup.zoo.algos import algo_class
from sb3_roundup.zoo.models import load_for_scenario, play_policy
from sb3_roundup.zoo.paths import shipped_evaluation, shipped_model_path, shipped_models, shipped_view, zoo_data
from sb3_roundup.zoo.plotting import learning_curve, plot_curves
from sb3_roundup.zoo.runs import read_sessions, run_args


def load_pretrained(algo: str, env_id: str, **load_kwargs: Any) -> BaseAlgorithm:
    """Load the shipped model of ``algo`` on ``env_id``, e.g. ``load_pretrained("gcmsa", "roundup-3v1")``.

    :param load_kwargs: passed to the algorithm's ``load`` (``env``, ``device``, ...). A model shipped
        with a view (:func:`~sb3_roundup.zoo.paths.shipped_view`) gets an ``env`` of ``env_id``
        wrapped in that view (``ViewedVecEnv``), so that it sees the observations it plays on.
    :raises ValueError: if no such model is shipped (the message lists the shipped ones).
    """
    view = parse_view(shipped_view(algo, env_id))
    env = load_kwargs.get("env")
    if view is not None and isinstance(env, VecEnv) and not isinstance(env, ViewedVecEnv):
        load_kwargs["env"] = ViewedVecEnv(env, view)
    return algo_class(algo).load(shipped_model_path(algo, env_id), **load_kwargs)


#: Episode k of a shipped model's card is seeded with CARD_SEED + k (validation episodes now:
#: ``sb3_roundup.protocol``).
CARD_SEED = LEGACY_CARD_SEED


def ship(
    run_folder: str | Path,
    use_best: bool = False,
    n_episodes: int = 100,
    overwrite: bool = False,
    zoo_folder: str | Path | None = None,
    comparison: str | Path | None = None,
    why: str | None = None,
    env: str | None = None,
    view: str | dict[str, Any] | None = None,
    model: str | Path | None = None,
) -> Path:
    """Copy a finished run's model into ``zoo/models/<algo>/<env>/`` with its evaluation, curve and card.

    The model goes without its replay buffer (SB3 zips never hold one). Its evaluation is on
    ``n_episodes`` episodes seeded ``CARD_SEED + k``. Refuses to replace a shipped model without
    ``overwrite``. ``zoo_folder`` defaults to the installed ``zoo/`` (the checkout's, editable).

    :param comparison: a ``compare`` output's ``results.json`` holding this run among its seeds: the
        card then lists every seed's score, and ``why`` (required with it) says why this seed is
        the one shipped.
    :param env: the preset the model is shipped for (default: the run's own), played through ``view``.
    :param view: the view the model plays ``env`` through (a name of ``VIEWS`` or its fields),
        written as ``view:`` in the shipped ``config.yml``.
    :param model: the file of the run to ship (default: its final model, or ``best_model.zip``),
        e.g. an averaged actor ``<env>_averaged_from_<steps>.zip``.
    """
    run = Path(run_folder)
    args = run_args(run)
    algo, run_env = args["algo"], args["env"]
    env_id = env or run_env
    shown = parse_view(view)
    if env_id != run_env and args["env_kwargs"]:
        raise ValueError(f"{run} trained with --env-kwargs {args['env_kwargs']}: ship it for its own env {run_env}")
    source = run / (model or ("best_model.zip" if use_best else f"{run_env}.zip"))
    if not source.exists():
        raise ValueError(f"{source} does not exist: the run has not finished")
    target = Path(zoo_folder or zoo_data()) / "models" / algo / env_id
    if (target / "model.zip").exists() and not overwrite:
        raise ValueError(f"{target} already holds a shipped model; pass --overwrite to replace it")
    env_kwargs = args["env_kwargs"] if env_id == run_env else {}
    loaded = load_for_scenario(algo, source, env_id, env_kwargs, view=shown)
    config = make_config(env_id, **env_kwargs)
    stats = run_episodes(config, play_policy(loaded, config, shown), n_episodes, seed=CARD_SEED)
    summary = {"algo": algo, "env": env_id, "seed": CARD_SEED, "n_timesteps": int(loaded.num_timesteps), **stats.summary()}
    if shown is not None:
        summary["view"], summary["trained_on"] = view_name(shown), run_env
    summary["successes"] = stats.success.tolist()  # per episode: tests replay the first few exactly
    summary["team_rewards"] = [round(float(r), 4) for r in stats.team_reward]
    sessions = read_sessions(run / run_env / "sessions.yml")
    summary["wall_seconds"] = round(sum(s["wall_seconds"] for s in sessions), 1)
    summary["machine"] = sessions[-1]["machine"] if sessions else "unknown"
    summary["source"] = f"{run.name}/{source.name}"
    if args.get("init_actor"):
        summary["init_actor"] = _first_stage(Path(args["init_actor"]))
    if comparison is not None:
        summary["seeds"], summary["why"] = _comparison_seeds(Path(comparison), algo, run), why
        if not why:
            raise ValueError("--comparison needs --why: say why this seed is the one shipped")

    target.mkdir(parents=True, exist_ok=True)
    with atomic_file(target / "model.zip") as file:
        file.write(source.read_bytes())
    with atomic_file(target / "config.yml", mode="w") as file:
        shipped = {"hyperparams": yaml.safe_load((run / run_env / "config.yml").read_text()), "args": args}
        yaml.safe_dump({**({"view": view_name(shown)} if shown else {}), **shipped}, file, sort_keys=False)
    with atomic_file(target / "evaluation.json", mode="w") as file:
        json.dump(summary, file, indent=2)
    plot_curves(
        target / "learning_curve.png",
        {f"{algo} seed {args['seed']}": [learning_curve(run)]},
        "success",
        "success rate (training-time evaluations)",
        f"{algo} on {run_env}",
    )
    with atomic_file(target / "README.md", mode="w") as file:
        file.write(
            model_card(summary, args, (run / "command.txt").read_text().strip(), (run / run_env / "config.yml").read_text())
        )
    return target


def _first_stage(init_actor: Path) -> dict[str, Any]:
    """What the card says of the run whose actor a curriculum's stage 2 started from (``--init-actor``)."""
    run = init_actor.parent
    args_files = list(run.glob("*/args.yml"))
    stage: dict[str, Any] = {"model": str(init_actor)}
    if len(args_files) == 1:  # a model from a run folder (not, say, a shipped model.zip)
        args = yaml.safe_load(args_files[0].read_text())
        sessions = read_sessions(args_files[0].parent / "sessions.yml")
        stage |= {"env": args["env"], "n_timesteps": args["n_timesteps"], "seed": args["seed"]}
        stage["wall_seconds"] = round(sum(s["wall_seconds"] for s in sessions), 1)
    return stage


def _comparison_seeds(results_file: Path, algo: str, run: Path) -> dict[str, Any]:
    """The scores of every seed of the ``compare`` row (a recipe of ``algo``, such as
    ``gcmsa-no-consistency``) that holds ``run``."""
    results = json.loads(results_file.read_text())
    holding = [name for name, runs in results["runs"].items() if run.resolve() in [Path(r).resolve() for r in runs]]
    if not holding:
        raise ValueError(f"{results_file} has no run {run} of {algo}; its {algo} runs are {results['runs'].get(algo, [])}")
    runs = results["runs"][holding[0]]
    row = next(r for r in results["rows"] if r["algo"] == holding[0])
    return {
        "comparison": str(results_file),
        "episodes": results["episodes"],
        "split": results.get("split", "held-out"),
        "heldout_seed": results.get("seed", results.get("heldout_seed")),
        "runs": [Path(r).name for r in runs],
        "success": row["per_seed"],
        "mean_success": row["success"],
    }


def _seeds_section(summary: dict[str, Any]) -> str:
    seeds = summary.get("seeds")
    if not seeds:
        return ""
    shipped = summary["source"].split("/")[0]
    rows = "\n".join(
        f"| {k} | {run} | {success:.2f} | {'shipped' if run == shipped else ''} |"
        for k, (run, success) in enumerate(zip(seeds["runs"], seeds["success"], strict=True))
    )
    mean, lo, hi = seeds["mean_success"]
    interval = f"95% bootstrap interval {lo:.2f}-{hi:.2f}" if lo is not None else f"{len(seeds['runs'])} seeds, no interval"
    return f"""
Every training seed of the recipe, on {seeds["episodes"]} {seeds["split"]} episodes (seeded {seeds["heldout_seed"]} + k;
`{seeds["comparison"]}`): mean success {mean:.2f} ({interval}).

| seed | run | success | |
|---:|---|---:|---|
{rows}

Why this seed: {summary["why"]}
"""


def model_card(summary: dict[str, Any], args: dict[str, Any], commands: str, config: str) -> str:
    """The card (``README.md``) of a shipped model: how it was trained and how it scores."""
    lo, hi = summary["success_ci95"]
    episodes = f"{summary['episodes']} episodes (episode k seeded {summary['seed']} + k)"
    rows = {
        "success": f"{summary['success_rate']:.2f} (95% Wilson interval {lo:.2f}-{hi:.2f}) over {episodes}",
        "team reward": f"{summary['mean_team_reward']:.1f} +- {summary['std_team_reward']:.1f} (summed over the UAVs)",
        "episode length": f"{summary['mean_length']:.0f} steps",
        "training": f"{summary['n_timesteps']:,} agent-steps, seed {args['seed']}",
        "wall time": f"{summary['wall_seconds'] / 60:.1f} min on {summary['machine']}, torch threads {args['torch_threads']}",
        "model": f"`{summary['source']}` of the run",
    }
    if summary.get("view"):
        rows["view"] = (
            f"trained on {summary['trained_on']}, played on {summary['env']} through the view `{summary['view']}` "
            "(`sb3_roundup.env.views`): a hand-written part of the controller"
        )
    stage = summary.get("init_actor")
    if stage:
        trained = ""
        if "env" in stage:
            minutes = stage["wall_seconds"] / 60
            trained = f" ({stage['n_timesteps']:,} agent-steps on {stage['env']}, seed {stage['seed']}, {minutes:.1f} min)"
        rows["actor started from"] = f"`{stage['model']}`{trained}; the critic started fresh (`--init-actor`)"
    table = "\n".join(f"| {key} | {value} |" for key, value in rows.items())
    rerun = f"sb3-roundup evaluate {summary['algo']} --env {summary['env']} -n {summary['episodes']} --seed {summary['seed']}"
    # (a shipped model's view is read from its config.yml: the command needs no --view)
    return f"""# {summary["algo"]} on {summary["env"]}

| | |
|---|---|
{table}
{_seeds_section(summary)}
Trained with (every command that ran the run; the first started it):

```bash
{commands}
```

Hyperparameters (`config.yml` beside this card holds them with the run's arguments):

```yaml
{config.strip()}
```

Re-evaluate: `{rerun}`. Learning curve: `learning_curve.png` (success over the training-time evaluations).
"""


def write_benchmark(path: str | Path | None = None) -> Path:
    """Regenerate ``zoo/benchmark.md`` from every shipped model's ``evaluation.json`` (never by hand)."""
    path = Path(path) if path is not None else zoo_data() / "benchmark.md"
    lines = [
        "# Shipped models",
        "",
        "Generated by `sb3-roundup benchmark` from each model's `evaluation.json`: episodes seeded",
        f"{CARD_SEED} + k, deterministic policy. Success with its 95% Wilson interval; team reward summed over the UAVs.",
        "A model with a view was trained on the preset in brackets and plays this one through the view.",
        "",
        "| algo | env_id | view | success (95% CI) | team reward (mean +- std) | n_timesteps | eval_episodes "
        "| wall time (min) |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for algo, env_id in shipped_models():
        e = shipped_evaluation(algo, env_id)
        if e is None:
            continue
        lo, hi = e["success_ci95"]
        steps, seconds = f"{e['n_timesteps']:,}", e["wall_seconds"]
        stage = e.get("init_actor") or {}
        if "env" in stage:  # a curriculum's model: its first stage's training counts too
            steps += f" + {stage['n_timesteps']:,} on {stage['env']}"
            seconds += stage["wall_seconds"]
        view = f"{e['view']} ({e['trained_on']})" if e.get("view") else ""
        lines.append(
            f"| {algo} | {env_id} | {view} | {e['success_rate']:.2f} ({lo:.2f}-{hi:.2f}) | {e['mean_team_reward']:.1f} +- "
            f"{e['std_team_reward']:.1f} | {steps} | {e['episodes']} | {seconds / 60:.1f} |"
        )
    with atomic_file(path, mode="w") as file:
        file.write("\n".join(lines) + "\n")
    return path
