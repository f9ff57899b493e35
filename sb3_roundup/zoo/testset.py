"""The test split: every seed of a finished recipe scored once, on the test episodes, into one record.

``<log_folder>/test/<preset>/<recipe>.json`` holds, per seed, the run's key, the model's sha256 and
its score (with its Wilson interval), the mean over seeds with its bootstrap interval (only with
:data:`~sb3_roundup.protocol.MIN_SEEDS` seeds or more), the commit the scores were made at and the
date. Once written it is only read: a second call with the same recipe returns it; one whose runs
differ from the record's (other seeds, other keys, a retrained model) is an error naming the
record, since a changed recipe is a new recipe and needs a new name. A controller's record is its
success over the same test episodes.
"""

from __future__ import annotations

import datetime
import json
import subprocess
from pathlib import Path
from typing import Any

from sb3_roundup.atomic import atomic_file
from sb3_roundup.env.config import make_config
from sb3_roundup.evaluation import EpisodeStats, JointPolicy, run_episodes
from sb3_roundup.protocol import MIN_SEEDS, TEST_SEED
from sb3_roundup.zoo.intervals import mean_interval
from sb3_roundup.zoo.runs import file_digest
from sb3_roundup.zoo.scores import Scored, play, score_record


def split_record_path(log_folder: str | Path, preset: str, recipe: str) -> Path:
    return Path(log_folder) / "test" / preset / f"{recipe}.json"


def git_commit(folder: Path | None = None) -> str:
    """``git rev-parse HEAD`` of the package's checkout, with ``+dirty`` when tracked files changed
    (``unknown`` outside a git checkout)."""
    folder = folder or Path(__file__).resolve().parents[2]

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=folder, capture_output=True, text=True, check=True).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")


def _header(recipe: str, preset: str, episodes: int) -> dict[str, Any]:
    return {
        "recipe": recipe,
        "preset": preset,
        "split": "test",
        "seed": TEST_SEED,
        "episodes": episodes,
        "commit": git_commit(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def _write_new(path: Path, record: dict[str, Any]) -> dict[str, Any]:
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists():
        raise ValueError(f"{path} already exists: a test record is written once")
    with atomic_file(path, mode="w") as file:
        json.dump(record, file, indent=1)
    return record


def read_record(path: Path) -> dict[str, Any] | None:
    return json.loads(path.read_text()) if path.exists() else None


def check_same_runs(path: Path, record: dict[str, Any], keys: dict[int, str], models: dict[int, Path]) -> None:
    """Refuse a recipe whose seeds, run keys or (where still there) models are not the record's."""
    recorded = {int(entry["seed"]): entry for entry in record["seeds"]}
    if {seed: entry["run_key"] for seed, entry in recorded.items()} != keys:
        raise ValueError(
            f"{path} scored seeds {sorted(recorded)} with run keys {[recorded[s]['run_key'] for s in sorted(recorded)]}; "
            f"the recipe now has seeds {sorted(keys)} with keys {[keys[s] for s in sorted(keys)]}: the test split is "
            "scored once per recipe, so a changed recipe needs a new name"
        )
    for seed, model in models.items():
        if model.exists() and file_digest(model) != recorded[seed]["model_sha256"]:
            raise ValueError(
                f"{path} scored another model for seed {seed} than {model} holds now (retrained?): the test split is "
                "scored once per recipe, so a changed recipe needs a new name"
            )


def score_recipe(
    path: Path, recipe: str, preset: str, scored: dict[int, Scored], episodes: int, verbose: int = 1
) -> dict[str, Any]:
    """Score every seed's model on the test episodes and write the record (``path`` must not exist)."""
    entries = []
    for seed, model in sorted(scored.items()):
        stats = play(model, TEST_SEED, episodes)
        record = score_record(model, "test", TEST_SEED, stats)
        entries.append(
            {
                "seed": seed,
                "run": str(model.run),
                **{k: record[k] for k in ("run_key", "model", "model_sha256", "view", "success_rate", "success_ci95")},
                **{k: record[k] for k in ("observation",) if k in record},
                "team_reward": record["team_reward"],
                "successes": record["successes"],
            }
        )
        if verbose:
            print(f"{recipe} seed {seed}: test success {record['success_rate']:.3f} on {episodes} episodes")
    successes = [e["success_rate"] for e in entries]
    shown = mean_interval(successes) if len(successes) >= MIN_SEEDS else None
    rewards = [e["team_reward"] for e in entries]
    summary = {
        "n_seeds": len(entries),
        "success": list(shown) if shown else [float(sum(successes) / len(successes)), None, None],
        "team_reward": list(mean_interval(rewards)) if shown else [float(sum(rewards) / len(rewards)), None, None],
        "interval": shown is not None,
    }
    return _write_new(path, {**_header(recipe, preset, episodes), "kind": "trained", **summary, "seeds": entries})


def score_controller(path: Path, name: str, preset: str, policy: JointPolicy, episodes: int) -> dict[str, Any]:
    """Score a controller on the test episodes and write its record (``path`` must not exist)."""
    stats: EpisodeStats = run_episodes(make_config(preset), policy, episodes, seed=TEST_SEED)
    summary = stats.summary()
    record = {
        **_header(name, preset, episodes),
        "kind": "controller",
        "n_seeds": 1,
        "success": [summary["success_rate"], *summary["success_ci95"]],
        "team_reward": [summary["mean_team_reward"]] * 3,
        "interval": True,
        "successes": stats.success.astype(int).tolist(),
    }
    return _write_new(path, record)
