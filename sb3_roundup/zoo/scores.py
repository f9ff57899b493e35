"""Scores of trained models on a split's episodes (``sb3_roundup.protocol``), kept as records.

A *validation* score is kept in the run folder, ``<run>/scores/<split>_<preset>_<view>_<model>_<seed>x<episodes>.json``
(``view`` its name, or ``none``; ``model`` the model file's stem: the final model, or an averaged
actor), with every episode's outcome and the model's sha256: it is read back while it is for the
same episodes, view and model (the model file is gone, or has that digest), so a comparison is
redone from run folders kept without their models. The *test* split is scored once per finished
recipe, all its seeds at once, into ``<log_folder>/test/<preset>/<recipe>.json``
(:mod:`sb3_roundup.zoo.test_record`).
"""

from __future__ import annotations

import datetime
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sb3_roundup.atomic import atomic_file
from sb3_roundup.env.config import make_config
from sb3_roundup.env.views import VIEWS, ReductionView, view_name
from sb3_roundup.evaluation import EpisodeStats, run_episodes
from sb3_roundup.zoo.models import load_for_scenario, play_policy
from sb3_roundup.zoo.runs import file_digest

#: A run's score records, one file each, in this sub-folder.
SCORES = "scores"


@dataclass(frozen=True)
class Scored:
    """What a recipe's seed is scored as: ``model`` (a file of the run folder ``run``, which may be gone)
    of ``algo``, played on ``preset`` through ``view``, with the observation options ``observation``
    (``RoundupConfig.OBSERVATION_FIELDS`` of the recipe's last stage); ``run_key`` the run's key."""

    run: Path
    algo: str
    model: Path
    preset: str
    view: ReductionView | None
    run_key: str
    observation: dict[str, Any] = field(default_factory=dict)


def view_label(view: ReductionView | None) -> str:
    """A view's name for file names: its name in ``VIEWS``, ``none``, or ``view-`` and a digest of its fields."""
    if view is None:
        return "none"
    named = view_name(view)
    if isinstance(named, str) and named in VIEWS:
        return named
    return "view-" + hashlib.sha256(json.dumps(view.to_dict(), sort_keys=True).encode()).hexdigest()[:8]


def record_path(scored: Scored, split: str, seed: int, episodes: int) -> Path:
    name = f"{split}_{scored.preset}_{view_label(scored.view)}_{scored.model.stem}_{seed}x{episodes}.json"
    return scored.run / SCORES / name


def current(record: dict[str, Any], model: Path) -> bool:
    """Whether a record scores the model now at ``model`` (by content), or the model is gone."""
    return not model.exists() or record.get("model_sha256") == file_digest(model)


def stored_score(scored: Scored, split: str, seed: int, episodes: int) -> dict[str, Any] | None:
    """The run's record of this score, if it has one that is current."""
    path = record_path(scored, split, seed, episodes)
    if not path.exists():
        return None
    record = json.loads(path.read_text())
    return record if current(record, scored.model) else None


def play(scored: Scored, seed: int, episodes: int) -> EpisodeStats:
    """Play the model on ``episodes`` episodes of its preset seeded ``seed + k``, through its view."""
    if not scored.model.exists():
        raise ValueError(f"{scored.model} does not exist: the run kept neither this model nor a score of these episodes")
    model = load_for_scenario(scored.algo, scored.model, scored.preset, scored.observation, view=scored.view)
    config = make_config(scored.preset, **scored.observation)
    return run_episodes(config, play_policy(model, config, scored.view), episodes, seed=seed)


def score_record(scored: Scored, split: str, seed: int, stats: EpisodeStats) -> dict[str, Any]:
    """What a record holds of one model's episodes."""
    summary = stats.summary()
    return {
        "split": split,
        "seed": seed,
        "episodes": summary["episodes"],
        "preset": scored.preset,
        "view": view_name(scored.view),
        "model": scored.model.name,
        "model_sha256": file_digest(scored.model),
        "run_key": scored.run_key,
        **({"observation": scored.observation} if scored.observation else {}),
        "success_rate": summary["success_rate"],
        "success_ci95": list(summary["success_ci95"]),
        "team_reward": summary["mean_team_reward"],
        "successes": stats.success.astype(int).tolist(),
        "team_rewards": [round(float(r), 3) for r in stats.team_reward],
        "date": datetime.date.today().isoformat(),
    }


def validation_score(scored: Scored, split: str, seed: int, episodes: int) -> dict[str, Any]:
    """The record of the model's score on the split's episodes: read back if the run has it, else
    played and written (atomically, a new file: an existing one is a score of another model only
    if it is stale, and then it is replaced by the current model's)."""
    found = stored_score(scored, split, seed, episodes)
    if found is not None:
        return found
    record = score_record(scored, split, seed, play(scored, seed, episodes))
    path = record_path(scored, split, seed, episodes)
    path.parent.mkdir(exist_ok=True)
    with atomic_file(path, mode="w") as file:
        json.dump(record, file)
    return record
