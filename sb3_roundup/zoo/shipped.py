"""The models shipped with the package, and where the zoo's data is installed.

``zoo/models/<algo>/<env>/`` holds ``model.zip`` (no replay buffer), ``config.yml``,
``evaluation.json`` (its held-out evaluation), ``learning_curve.png`` and a card ``README.md``.
The ``zoo/`` folder is installed as the package ``sb3_roundup.zoo_files``, so the models are found
from any working directory, after ``pip install .`` as after ``pip install -e .``.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm


def zoo_data() -> Path:
    """The installed ``zoo/`` folder: the checkout's own after ``pip install -e .``, the wheel's otherwise."""
    return Path(str(resources.files("sb3_roundup.zoo_files")))


def shipped_models() -> list[tuple[str, str]]:
    """``(algo, env)`` of every shipped model, sorted."""
    root = zoo_data() / "models"
    return sorted((p.parent.parent.name, p.parent.name) for p in root.glob("*/*/model.zip"))


def shipped_model_path(algo: str, env_id: str) -> Path:
    """The shipped ``model.zip`` of ``algo`` on ``env_id``; a missing one names what is shipped."""
    path = zoo_data() / "models" / algo / env_id / "model.zip"
    if not path.exists():
        shipped = ", ".join(f"{a} on {e}" for a, e in shipped_models()) or "none"
        raise ValueError(f"no shipped model for {algo} on {env_id}; shipped: {shipped}")
    return path


def shipped_evaluation(algo: str, env_id: str) -> dict[str, Any] | None:
    """The held-out evaluation written next to a shipped model (``evaluation.json``), if any."""
    path = zoo_data() / "models" / algo / env_id / "evaluation.json"
    return json.loads(path.read_text()) if path.exists() else None


def load_pretrained(algo: str, env_id: str, **load_kwargs: Any) -> BaseAlgorithm:
    """Load the shipped model of ``algo`` on ``env_id``, e.g. ``load_pretrained("gcmsa", "roundup-3v1")``.

    :param load_kwargs: passed to the algorithm's ``load`` (``env``, ``device``, ...).
    :raises ValueError: if no such model is shipped (the message lists the shipped ones).
    """
    from sb3_roundup.zoo.algos import algo_class

    return algo_class(algo).load(shipped_model_path(algo, env_id), **load_kwargs)


#: Episode k of a shipped model's evaluation is seeded with CARD_SEED + k (held out from training,
#: from the training-time evaluations and from ``compare``'s episodes).
CARD_SEED = 3_000_000


def ship(
    run_folder: str | Path,
    use_best: bool = False,
    n_episodes: int = 100,
    overwrite: bool = False,
    zoo_folder: str | Path | None = None,
    comparison: str | Path | None = None,
    why: str | None = None,
) -> Path:
    """Copy a finished run's model into ``zoo/models/<algo>/<env>/`` with its evaluation, curve and card.

    The model goes without its replay buffer (SB3 zips never hold one). Its evaluation is on
    ``n_episodes`` held-out episodes (seeded ``CARD_SEED + k``). Refuses to replace a shipped model
    without ``overwrite``. ``zoo_folder`` defaults to the installed ``zoo/`` (the checkout's, editable).

    :param comparison: a ``compare`` output's ``results.json`` holding this run among its seeds: the
        card then lists every seed's held-out score, and ``why`` (required with it) says why this
        seed is the one shipped.
    """
    import yaml

    from sb3_roundup.atomic import atomic_file
    from sb3_roundup.evaluation import model_policy, run_episodes
    from sb3_roundup.zoo.compare import learning_curve, plot_curves
    from sb3_roundup.zoo.models import load_for_scenario

    run = Path(run_folder)
    args_files = list(run.glob("*/args.yml"))
    if len(args_files) != 1:
        raise ValueError(f"{run} is not a run folder (no <env>/args.yml inside)")
    args = yaml.safe_load(args_files[0].read_text())
    algo, env_id = args["algo"], args["env"]
    source = run / ("best_model.zip" if use_best else f"{env_id}.zip")
    if not source.exists():
        raise ValueError(f"{source} does not exist: the run has not finished")
    target = Path(zoo_folder or zoo_data()) / "models" / algo / env_id
    if (target / "model.zip").exists() and not overwrite:
        raise ValueError(f"{target} already holds a shipped model; pass --overwrite to replace it")
    model = load_for_scenario(algo, source, env_id, args["env_kwargs"])
    stats = run_episodes(env_id, model_policy(model), n_episodes, seed=CARD_SEED, **args["env_kwargs"])
    summary = {"algo": algo, "env": env_id, "seed": CARD_SEED, "n_timesteps": int(model.num_timesteps), **stats.summary()}
    summary["successes"] = stats.success.tolist()  # per episode: tests replay the first few exactly
    summary["team_rewards"] = [round(float(r), 4) for r in stats.team_reward]
    sessions_file = run / env_id / "sessions.yml"
    sessions = yaml.safe_load(sessions_file.read_text()) if sessions_file.exists() else []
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
        yaml.safe_dump(
            {"hyperparams": yaml.safe_load((run / env_id / "config.yml").read_text()), "args": args}, file, sort_keys=False
        )
    with atomic_file(target / "evaluation.json", mode="w") as file:
        json.dump(summary, file, indent=2)
    plot_curves(
        target / "learning_curve.png",
        {f"{algo} seed {args['seed']}": [learning_curve(run)]},
        "success",
        "success rate (training-time evaluations)",
        f"{algo} on {env_id}",
    )
    with atomic_file(target / "README.md", mode="w") as file:
        file.write(
            model_card(summary, args, (run / "command.txt").read_text().strip(), (run / env_id / "config.yml").read_text())
        )
    return target


def _first_stage(init_actor: Path) -> dict[str, Any]:
    """What the card says of the run whose actor a curriculum's stage 2 started from (``--init-actor``)."""
    import yaml

    run = init_actor.parent
    args_files = list(run.glob("*/args.yml"))
    stage: dict[str, Any] = {"model": str(init_actor)}
    if len(args_files) == 1:  # a model from a run folder (not, say, a shipped model.zip)
        args = yaml.safe_load(args_files[0].read_text())
        sessions_file = args_files[0].parent / "sessions.yml"
        sessions = yaml.safe_load(sessions_file.read_text()) if sessions_file.exists() else []
        stage |= {"env": args["env"], "n_timesteps": args["n_timesteps"], "seed": args["seed"]}
        stage["wall_seconds"] = round(sum(s["wall_seconds"] for s in sessions), 1)
    return stage


def _comparison_seeds(results_file: Path, algo: str, run: Path) -> dict[str, Any]:
    """The held-out scores of every seed of the ``compare`` row (``algo`` or one of its variants, such as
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
        "heldout_seed": results["heldout_seed"],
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
    return f"""
Every training seed of the recipe, on {seeds["episodes"]} held-out episodes (seeded {seeds["heldout_seed"]} + k;
`{seeds["comparison"]}`): mean success {mean:.2f} (95% bootstrap interval {lo:.2f}-{hi:.2f}).

| seed | run | success | |
|---:|---|---:|---|
{rows}

Why this seed: {summary["why"]}
"""


def model_card(summary: dict[str, Any], args: dict[str, Any], commands: str, config: str) -> str:
    """The card (``README.md``) of a shipped model: how it was trained and how it scores."""
    lo, hi = summary["success_ci95"]
    episodes = f"{summary['episodes']} held-out episodes (episode k seeded {summary['seed']} + k)"
    rows = {
        "success": f"{summary['success_rate']:.2f} (95% Wilson interval {lo:.2f}-{hi:.2f}) over {episodes}",
        "team reward": f"{summary['mean_team_reward']:.1f} +- {summary['std_team_reward']:.1f} (summed over the UAVs)",
        "episode length": f"{summary['mean_length']:.0f} steps",
        "training": f"{summary['n_timesteps']:,} agent-steps, seed {args['seed']}",
        "wall time": f"{summary['wall_seconds'] / 60:.1f} min on {summary['machine']}, torch threads {args['torch_threads']}",
        "model": f"`{summary['source']}` of the run",
    }
    stage = summary.get("init_actor")
    if stage:
        trained = ""
        if "env" in stage:
            minutes = stage["wall_seconds"] / 60
            trained = f" ({stage['n_timesteps']:,} agent-steps on {stage['env']}, seed {stage['seed']}, {minutes:.1f} min)"
        rows["actor started from"] = f"`{stage['model']}`{trained}; the critic started fresh (`--init-actor`)"
    table = "\n".join(f"| {key} | {value} |" for key, value in rows.items())
    rerun = f"sb3-roundup evaluate {summary['algo']} --env {summary['env']} -n {summary['episodes']} --seed {summary['seed']}"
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
    from sb3_roundup.atomic import atomic_file

    path = Path(path) if path is not None else zoo_data() / "benchmark.md"
    lines = [
        "# Shipped models",
        "",
        "Generated by `sb3-roundup benchmark` from each model's `evaluation.json`: held-out episodes seeded",
        f"{CARD_SEED} + k, deterministic policy. Success with its 95% Wilson interval; team reward summed over the UAVs.",
        "",
        "| algo | env_id | success (95% CI) | team reward (mean +- std) | n_timesteps | eval_episodes | wall time (min) |",
        "|---|---|---:|---:|---:|---:|---:|",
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
        lines.append(
            f"| {algo} | {env_id} | {e['success_rate']:.2f} ({lo:.2f}-{hi:.2f}) | {e['mean_team_reward']:.1f} +- "
            f"{e['std_team_reward']:.1f} | {steps} | {e['episodes']} | {seconds / 60:.1f} |"
        )
    with atomic_file(path, mode="w") as file:
        file.write("\n".join(lines) + "\n")
    return path
