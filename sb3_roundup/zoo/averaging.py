"""A run's actor averaged over its checkpoints: stochastic weight averaging (Izmailov et al., 2018)
along the run.

An actor played far from the states it was trained on (a roundup-4v1 actor on a two-target preset
through a view) does much better at some checkpoints than at others, while on its own preset they
all do alike; the mean of the actors of a late part of the run is one network of the same
architecture that does not depend on which checkpoint happened to be last. A recipe's
``average_from`` (``zoo/recipes/``) picks the part, on validation episodes; the measurements are in
the lab notebook (``docs/``).
"""

from __future__ import annotations

import re
from pathlib import Path

import torch as th

from sb3_roundup.zoo.algos import algo_class
from sb3_roundup.zoo.models import load_saved

_CHECKPOINT = re.compile(r"rl_model_(\d+)_steps\.zip")


def checkpoints_from(run: Path, from_steps: int) -> dict[int, Path]:
    """The run's model checkpoints (``checkpoints/rl_model_N_steps.zip``) with N >= ``from_steps``, by N."""
    found = {}
    for path in (run / "checkpoints").glob("rl_model_*_steps.zip"):
        match = _CHECKPOINT.fullmatch(path.name)
        if match and int(match.group(1)) >= from_steps:
            found[int(match.group(1))] = path
    return dict(sorted(found.items()))


def averaged_model_path(run: Path, env_id: str, from_steps: int) -> Path:
    """Where :func:`average_actor` writes the averaged model of ``run``."""
    return run / f"{env_id}_averaged_from_{from_steps}.zip"


def average_actor(run: str | Path, algo: str, env_id: str, from_steps: int) -> Path:
    """Save the run's final model with its actor (and actor target, where it has one: not MAPPO)
    replaced by the mean of the actors of its checkpoints from ``from_steps`` agent-steps on; return its path
    (:func:`averaged_model_path`). An averaged model already there is kept, not rewritten: the
    checkpoints it averages do not change once written.

    :raises ValueError: if the run has no final model, or fewer than two checkpoints from
        ``from_steps`` on (naming the folder and the checkpoints it has).
    """
    run = Path(run)
    out = averaged_model_path(run, env_id, from_steps)
    if out.exists():
        return out
    final = run / f"{env_id}.zip"
    if not final.exists():
        raise ValueError(f"{run} has no final model {final.name}: an unfinished run cannot be averaged")
    checkpoints = checkpoints_from(run, from_steps)
    if len(checkpoints) < 2:
        kept = sorted(checkpoints_from(run, 0))
        raise ValueError(
            f"{run} has {len(checkpoints)} checkpoint(s) from {from_steps:,} agent-steps on (it has {kept or 'none'}): "
            "averaging needs two or more (train with --save-freq)"
        )
    cls = algo_class(algo)
    actors = [load_saved(cls, path, "checkpoint").actor.state_dict() for path in checkpoints.values()]
    mean = {
        name: th.stack([actor[name] for actor in actors]).mean(dim=0) if value.is_floating_point() else value
        for name, value in actors[-1].items()
    }
    model = load_saved(cls, final, "model")
    model.actor.load_state_dict(mean)
    if model.actor_target is not None:
        model.actor_target.load_state_dict(mean)
    model.save(out)
    return out
