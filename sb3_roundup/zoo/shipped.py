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
