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
from sb3_roundup.env.config import SCENARIOS, make_config
from sb3_roundup.env.views import ViewedVecEnv, parse_view, view_name
from sb3_roundup.evaluation import run_episodes
from sb3_roundup.protocol import LEGACY_CARD_SEED, LEGACY_HELDOUT_SEED, MIN_SEEDS, TEST_SEED, VALIDATION_SEED
from sb3_roundup.zoo.algos import algo_class
from sb3_roundup.zoo.models import load_for_scenario, load_saved, play_policy
from sb3_roundup.zoo.paths import shipped_evaluation, shipped_model_path, shipped_models, shipped_view, zoo_data
from sb3_roundup.zoo.plotting import learning_curve, plot_curves
from sb3_roundup.zoo.runs import file_digest, read_sessions, run_args


def load_pretrained(algo: str, env_id: str, **load_kwargs: Any) -> BaseAlgorithm:
    """Load the shipped model of ``algo`` on ``env_id``, e.g. ``load_pretrained("gcmsa", "roundup-3v1")``,
    as data (:mod:`sb3_roundup.zoo.safe_load`: nothing in the file is unpickled).

    :param algo: an algorithm of ``ALGOS``; ``env_id`` a preset of ``SCENARIOS`` (nothing else: they
        name a folder of the zoo).
    :param load_kwargs: ``env``, ``device`` (default ``"auto"``), and saved arguments to override. A model
        shipped with a view (:func:`~sb3_roundup.zoo.paths.shipped_view`) gets an ``env`` of ``env_id``
        wrapped in that view (``ViewedVecEnv``), so that it sees the observations it plays on.
    :raises ValueError: for an unknown algorithm or preset, or if no such model is shipped (the
        message lists the shipped ones).
    """
    cls = algo_class(algo)
    if env_id not in SCENARIOS:
        raise ValueError(f"unknown env {env_id!r}; allowed: {sorted(SCENARIOS)}")
    if "custom_objects" in load_kwargs:
        raise ValueError("load_pretrained reads models as data and takes no custom_objects (SB3's load takes them)")
    path = shipped_model_path(algo, env_id)
    view = parse_view(shipped_view(algo, env_id))
    env = load_kwargs.pop("env", None)
    if view is not None and isinstance(env, VecEnv) and not isinstance(env, ViewedVecEnv):
        env = ViewedVecEnv(env, view)
    device = load_kwargs.pop("device", "auto")
    return load_saved(cls, path, "shipped model", env=env, device=device, **load_kwargs)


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
    test_record: str | Path | None = None,
) -> Path:
    """Copy a finished run's model into ``zoo/models/<algo>/<env>/`` with its evaluation, curve and card.

    The model goes without its replay buffer (SB3 zips never hold one). With ``test_record`` (the
    recipe's record of the test split, ``sb3-roundup compare --split test``) the card's evaluation is
    the model's test score, played again on the same episodes, and the card gives the recipe's
    all-seed test mean beside it; without, it is ``n_episodes`` validation episodes and the card says
    the model is not scored on the test set. Refuses to replace a shipped model without
    ``overwrite``. ``zoo_folder`` defaults to the installed ``zoo/`` (the checkout's, editable).

    :param comparison: a ``compare`` output's ``results.json`` holding this run among its seeds: the
        card then lists every seed's score.
    :param why: how this model was chosen, and on which episodes (required: the card says it).
    :param env: the preset the model is shipped for (default: the run's own), played through ``view``.
    :param view: the view the model plays ``env`` through (a name of ``VIEWS`` or its fields),
        written as ``view:`` in the shipped ``config.yml``.
    :param model: the file of the run to ship (default: its final model, or ``best_model.zip``),
        e.g. an averaged actor ``<env>_averaged_from_<steps>.zip``.
    """
    if not why:
        raise ValueError("ship needs --why: say how this model was chosen, and on which episodes")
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
    test = _test_entry(Path(test_record), run, source, env_id) if test_record is not None else None
    env_kwargs = args["env_kwargs"] if env_id == run_env else {}
    loaded = load_for_scenario(algo, source, env_id, env_kwargs, view=shown)
    config = make_config(env_id, **env_kwargs)
    seed, episodes = (TEST_SEED, test["episodes"]) if test else (VALIDATION_SEED, n_episodes)
    stats = run_episodes(config, play_policy(loaded, config, shown), episodes, seed=seed)
    if test and stats.success_rate != test["success"][0]:
        raise ValueError(
            f"{source} scores {stats.success_rate:.3f} on the test episodes, not the {test['success'][0]:.3f} of "
            f"{test_record}: the record scored another model"
        )
    summary = {"algo": algo, "env": env_id, "seed": seed, "n_timesteps": int(loaded.num_timesteps), **stats.summary()}
    if shown is not None:
        summary["view"], summary["trained_on"] = view_name(shown), run_env
    summary["successes"] = stats.success.tolist()  # per episode: tests replay the first few exactly
    summary["team_rewards"] = [round(float(r), 4) for r in stats.team_reward]
    sessions = read_sessions(run / run_env / "sessions.yml")
    summary["wall_seconds"] = round(sum(s["wall_seconds"] for s in sessions), 1)
    summary["machine"] = sessions[-1]["machine"] if sessions else "unknown"
    summary["source"] = f"{run.name}/{source.name}"
    summary["commands"] = (run / "command.txt").read_text().strip()
    summary["chosen"], summary["test"] = why, test
    if args.get("init_actor"):
        summary["init_actor"] = _first_stage(Path(args["init_actor"]))
    if comparison is not None:
        summary["seeds"] = _comparison_seeds(Path(comparison), algo, run)

    target.mkdir(parents=True, exist_ok=True)
    with atomic_file(target / "model.zip") as file:
        file.write(source.read_bytes())
    shipped = {"hyperparams": yaml.safe_load((run / run_env / "config.yml").read_text()), "args": args}
    shipped = {**({"view": view_name(shown)} if shown else {}), **shipped}
    with atomic_file(target / "config.yml", mode="w") as file:
        yaml.safe_dump(shipped, file, sort_keys=False)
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
        file.write(model_card(summary, shipped))
    return target


def _test_entry(record_file: Path, run: Path, source: Path, env_id: str) -> dict[str, Any]:
    """What the card says of the test split: this model's score in the recipe's test record, and the recipe's mean."""
    record = json.loads(record_file.read_text()) if record_file.exists() else None
    if record is None or record.get("split") != "test" or record.get("kind") != "trained":
        raise ValueError(f"--test-record {record_file} is not a trained recipe's record of `compare --split test`")
    if record["preset"] != env_id:
        raise ValueError(f"--test-record {record_file} scored {record['preset']}, not {env_id}")
    entry = next((e for e in record["seeds"] if Path(e["run"]).resolve() == run.resolve()), None)
    if entry is None:
        runs = [e["run"] for e in record["seeds"]]
        raise ValueError(f"--test-record {record_file} has no seed of {run}; its runs are {runs}")
    if entry["model_sha256"] != file_digest(source):
        raise ValueError(f"--test-record {record_file} scored {entry['model']} of {run}, not {source.name}")
    return {
        "record": str(record_file),
        "recipe": record["recipe"],
        "commit": record["commit"],
        "episodes": record["episodes"],
        "seed": entry["seed"],
        "success": [entry["success_rate"], *entry["success_ci95"]],
        "recipe_success": record["success"],
        "n_seeds": record["n_seeds"],
    }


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


def episode_set(seed: int) -> str:
    """What the episodes seeded ``seed`` + k are for (``sb3_roundup.protocol``)."""
    return {
        TEST_SEED: "test",
        VALIDATION_SEED: "validation",
        LEGACY_CARD_SEED: "validation (the model cards' episodes of earlier releases)",
        LEGACY_HELDOUT_SEED: "validation (the held-out set of earlier releases)",
    }.get(seed, "other")


def _seeds_section(summary: dict[str, Any]) -> str:
    seeds = summary.get("seeds")
    if not seeds:
        return ""
    shipped = seeds.get("shipped", summary["source"].split("/")[0])
    rows = "\n".join(
        f"| {k} | {run} | {success:.2f} | {'shipped' if run == shipped else ''} |"
        for k, (run, success) in enumerate(zip(seeds["runs"], seeds["success"], strict=True))
    )
    mean, lo, hi = seeds["mean_success"]
    interval = f"95% bootstrap interval {lo:.2f}-{hi:.2f}" if lo is not None and len(seeds["runs"]) >= MIN_SEEDS else None
    interval = interval or f"{len(seeds['runs'])} seeds, no interval"
    where = episode_set(seeds["heldout_seed"]) if isinstance(seeds["heldout_seed"], int) else seeds["split"]
    return f"""
Every training seed of the recipe, on {seeds["episodes"]} episodes of the {where} set (seeded {seeds["heldout_seed"]} + k;
`{seeds["comparison"]}`): mean success {mean:.2f} ({interval}).

| seed | run | success | |
|---:|---|---:|---|
{rows}
"""


def _test_row(summary: dict[str, Any]) -> str:
    test = summary.get("test")
    if not test:
        return "not scored on the test set (episodes seeded 5,000,000 + k): every score on this card is a validation score"
    rate, lo, hi = test["success"]
    mean, mean_lo, mean_hi = test["recipe_success"]
    recipe = f"{mean:.2f} over its {test['n_seeds']} seeds"
    recipe += f" (95% bootstrap interval {mean_lo:.2f}-{mean_hi:.2f})" if mean_lo is not None else " (no interval)"
    return (
        f"{rate:.2f} (95% Wilson interval {lo:.2f}-{hi:.2f}) over {test['episodes']} test episodes; the recipe "
        f"`{test['recipe']}`: {recipe}; scored once at commit {test['commit'][:12]} (`{test['record']}`)"
    )


def model_card(summary: dict[str, Any], shipped_config: dict[str, Any]) -> str:
    """The card (``README.md``) of a shipped model, from its ``evaluation.json`` and ``config.yml``: how it
    was trained, through which view, how it was chosen, and how it scores."""
    args = shipped_config.get("args") or {}
    lo, hi = summary["success_ci95"]
    where = episode_set(summary["seed"])
    episodes = f"{summary['episodes']} episodes of the {where} set (episode k seeded {summary['seed']} + k)"
    trained_on = summary.get("trained_on", summary["env"])
    rows = {
        "trained": f"{summary['n_timesteps']:,} agent-steps on {trained_on}, seed {args.get('seed', '?')}",
        "view": (
            f"plays {summary['env']} through the view `{summary['view']}` (`sb3_roundup.env.views`): a hand-written "
            "reduction of the observation, part of the controller, not learnt"
            if summary.get("view")
            else "none: it sees the preset's whole observation"
        ),
        "how it was chosen": summary.get("chosen") or "not recorded",
        "test": _test_row(summary),
        "success on this card's episodes": f"{summary['success_rate']:.2f} (95% Wilson interval {lo:.2f}-{hi:.2f}) "
        f"over {episodes}",
        "team reward": f"{summary['mean_team_reward']:.1f} +- {summary['std_team_reward']:.1f} (summed over the UAVs)",
        "episode length": f"{summary['mean_length']:.0f} steps",
        "wall time": f"{summary['wall_seconds'] / 60:.1f} min on {summary['machine']}, torch threads "
        f"{args.get('torch_threads', '?')}",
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
    # (a shipped model's view is read from its config.yml: the command needs no --view)
    hyperparams = yaml.safe_dump(shipped_config.get("hyperparams") or {}, sort_keys=False).strip()
    return f"""# {summary["algo"]} on {summary["env"]}

| | |
|---|---|
{table}
{_seeds_section(summary)}
Trained with (every command that ran the run; the first started it):

```bash
{summary.get("commands", "not recorded")}
```

Hyperparameters (`config.yml` beside this card holds them with the run's arguments):

```yaml
{hyperparams}
```

Re-evaluate: `{rerun}`. Learning curve: `learning_curve.png` (success over the training-time evaluations).
"""


def write_cards(zoo_folder: str | Path | None = None) -> list[Path]:
    """Regenerate every shipped model's card from its ``evaluation.json`` and ``config.yml`` (never by hand)."""
    written = []
    for folder in sorted((Path(zoo_folder or zoo_data()) / "models").glob("*/*")):
        if not (folder / "evaluation.json").exists():
            continue
        summary = json.loads((folder / "evaluation.json").read_text())
        config = yaml.safe_load((folder / "config.yml").read_text()) if (folder / "config.yml").exists() else {}
        with atomic_file(folder / "README.md", mode="w") as file:
            file.write(model_card(summary, config or {}))
        written.append(folder / "README.md")
    return written


def write_benchmark(path: str | Path | None = None) -> Path:
    """Regenerate ``zoo/benchmark.md`` from every shipped model's ``evaluation.json`` (never by hand)."""
    path = Path(path) if path is not None else zoo_data() / "benchmark.md"
    lines = [
        "# Shipped models",
        "",
        "Generated by `sb3-roundup benchmark` from each model's `evaluation.json`, deterministic policy. Success with",
        "its 95% Wilson interval on the card's episodes, whose set the column says (`sb3_roundup.protocol`); the test",
        "column is the model's score on the test episodes (5,000,000 + k) where its recipe has been scored there. A",
        "model with a view was trained on the preset in brackets and plays this one through the view, a hand-written",
        "reduction of its observation. How each model was trained and chosen is on its card (`models/ALGO/ENV/README.md`).",
        "",
        "| algo | env_id | view | success (95% CI) | episodes | test | team reward (mean +- std) | n_timesteps "
        "| wall time (min) |",
        "|---|---|---|---:|---|---:|---:|---:|---:|",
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
        test = f"{e['test']['success'][0]:.2f}" if e.get("test") else "not scored"
        lines.append(
            f"| {algo} | {env_id} | {view} | {e['success_rate']:.2f} ({lo:.2f}-{hi:.2f}) | {e['episodes']} "
            f"{episode_set(e['seed']).split(' ')[0]} | {test} | {e['mean_team_reward']:.1f} +- {e['std_team_reward']:.1f} "
            f"| {steps} | {seconds / 60:.1f} |"
        )
    with atomic_file(path, mode="w") as file:
        file.write("\n".join(lines) + "\n")
    return path
