"""Where the zoo's installed data lives: ``zoo/`` (hyperparameter files, recipes, shipped models).

The top-level ``zoo/`` folder is installed as the package ``sb3_roundup.zoo_files``, so its files
are found from any working directory, after ``pip install .`` as after ``pip install -e .``. A
shipped model is ``zoo/models/<algo>/<env>/`` with ``model.zip`` (no replay buffer), ``config.yml``
(its hyperparameters and run arguments, and a top-level ``view:`` when the model plays the preset
through an observation view), ``evaluation.json``, ``learning_curve.png`` and a card ``README.md``.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

import yaml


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
    """The evaluation written next to a shipped model (``evaluation.json``), if any."""
    path = zoo_data() / "models" / algo / env_id / "evaluation.json"
    return json.loads(path.read_text()) if path.exists() else None


def shipped_view(algo: str, env_id: str) -> str | dict[str, Any] | None:
    """The view a shipped model plays ``env_id`` through (``view:`` of its ``config.yml``), or ``None``."""
    path = shipped_model_path(algo, env_id).with_name("config.yml")
    config = (yaml.safe_load(path.read_text()) if path.exists() else None) or {}
    return config.get("view")
