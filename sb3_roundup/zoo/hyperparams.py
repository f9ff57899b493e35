"""Hyperparameter files in the rl-baselines3-zoo format, and their translation into algorithm arguments.

``zoo/hyperparams/<algo>.yml`` is keyed by env id, with an optional ``default:`` block that the env's
block is laid over::

    roundup-3v1:
      n_timesteps: !!float 1.2e6     # agent-steps, as SB3 counts them
      policy: MlpPolicy
      n_envs: 8                      # arenas stepped together (each has N agent slots)
      learning_rate: lin_1e-3        # a linear schedule from 1e-3 to 0
      noise_type: normal             # exploration noise of off-policy algorithms
      noise_std: 0.1
      policy_kwargs: "dict(net_arch=[256, 256])"
      env_kwargs: {max_steps: 200}   # RoundupConfig overrides
      view: as-4v1                   # train through an observation view (sb3_roundup.env.views)

The zoo's own keys (:data:`ZOO_KEYS`) say how to build and run the experiment; every other key is a
keyword argument of the algorithm and is checked against what that algorithm accepts. ``policy_kwargs``
is a mapping, or (rl-zoo's way) a ``dict(...)`` string, read as data (:mod:`sb3_roundup.zoo.literals`:
literals, lists, ``dict(key=value)`` and a short list of names such as ``nn.ReLU``), never evaluated.
``view`` names a view of :data:`~sb3_roundup.env.views.VIEWS` or gives its fields:
the run's policy then sees every observation through it (``ViewedVecEnv``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

from sb3_roundup.env.config import SCENARIOS, make_config
from sb3_roundup.env.views import ReductionView, parse_view
from sb3_roundup.zoo.algos import OFF_POLICY, check_arguments, check_policy, check_values
from sb3_roundup.zoo.literals import parse_policy_kwargs
from sb3_roundup.zoo.paths import zoo_data
from sb3_roundup.zoo.yaml_io import read_mapping

#: Keys of a hyperparameter block that the zoo consumes itself rather than passing to the algorithm.
ZOO_KEYS = ("n_timesteps", "policy", "n_envs", "env_kwargs", "noise_type", "noise_std", "view")
#: Noise types of the ``noise_type`` key.
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")
#: Argument values that may be written as schedules (``lin_<start>``).
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")


@dataclass
class Experiment:
    """What one training run is made of: the algorithm's arguments and how to build its environment.

    :param algo: the algorithm's command-line name.
    :param env_id: the scenario.
    :param hyperparams: the merged block as written (strings kept), for ``config.yml``.
    """

    algo: str
    env_id: str
    hyperparams: dict[str, Any]
    n_timesteps: int = 0
    policy: str = "MlpPolicy"
    n_envs: int = 8
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    view: ReductionView | None = None


def hyperparams_path(algo: str, folder: str | Path | None = None) -> Path:
    """``<folder>/<algo>.yml``; by default the files shipped with the package."""
    if folder is None:
        folder = zoo_data() / "hyperparams"
    return Path(folder) / f"{algo}.yml"


def load_block(algo: str, env_id: str, folder: str | Path | None = None) -> dict[str, Any]:
    """The hyperparameters of ``algo`` on ``env_id``: the ``default:`` block with the env's block laid over it."""
    path = hyperparams_path(algo, folder)
    if not path.exists():
        raise ValueError(f"no hyperparameter file {path} for algorithm {algo!r}")
    blocks = read_mapping(path, str(path), "of env ids (or 'default') to blocks of key: value", empty={})
    if not all(isinstance(v, dict) for v in blocks.values()):
        raise ValueError(f"{path} must map env ids (or 'default') to blocks of key: value")
    unknown = sorted(set(blocks) - set(SCENARIOS) - {"default"})
    if unknown:
        raise ValueError(f"{path}: unknown env id(s) {unknown}; allowed: {sorted(SCENARIOS)} and 'default'")
    if env_id not in blocks and "default" not in blocks:
        raise ValueError(f"{path} has no block for {env_id!r} and no 'default' block")
    return {**blocks.get("default", {}), **blocks.get(env_id, {})}


def parse_overrides(pairs: list[str] | None) -> dict[str, Any]:
    """``-params key:value ...`` as a dict; values are read as YAML (numbers, lists, booleans, strings)."""
    overrides: dict[str, Any] = {}
    for pair in pairs or []:
        key, sep, value = pair.partition(":")
        if not sep or not key:
            raise ValueError(f"-params {pair!r} is malformed: write key:value, e.g. learning_rate:0.001")
        try:
            overrides[key] = _number_or_itself(yaml.safe_load(value))
        except yaml.YAMLError:
            raise ValueError(f"-params {key}: cannot read the value {value!r}") from None
    return overrides


def _number_or_itself(value: Any) -> Any:
    """``5e-4`` as 0.0005: YAML 1.1, which PyYAML reads, takes a float without a dot for a string."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def linear_schedule(start: float) -> Callable[[float], float]:
    """SB3 schedule from ``start`` at the beginning of training down to 0 at the end."""

    def schedule(progress_remaining: float) -> float:
        return progress_remaining * start

    return schedule


def _schedule(key: str, value: Any) -> Any:
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            return linear_schedule(float(value[4:]))
        except ValueError:
            raise ValueError(f"hyperparameter {key}={value!r}: a schedule is written lin_<number>, e.g. lin_1e-3") from None
    if isinstance(value, str):
        raise ValueError(f"hyperparameter {key}={value!r} is invalid: must be a number or a schedule lin_<number>")
    return value


def policy_kwargs_value(value: Any) -> dict[str, Any]:
    """A block's ``policy_kwargs`` as a dict: a mapping as it is, a ``dict(...)`` string parsed as data
    (:func:`~sb3_roundup.zoo.literals.parse_policy_kwargs`: a file or run folder from someone else runs nothing)."""
    if isinstance(value, str):
        value = parse_policy_kwargs(value)
    if not isinstance(value, dict):
        raise ValueError(f"hyperparameter policy_kwargs must be a dict or a 'dict(...)' string, got {value!r}")
    return dict(value)


def build_experiment(
    algo: str,
    env_id: str,
    overrides: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    folder: str | Path | None = None,
) -> Experiment:
    """Read ``algo``'s block for ``env_id``, lay ``-params`` overrides and ``--env-kwargs`` over it, and check it.

    :raises ValueError: naming the bad key or value and what is allowed.
    """
    if env_id not in SCENARIOS:
        raise ValueError(f"unknown env {env_id!r}; allowed: {sorted(SCENARIOS)}")
    block = {**load_block(algo, env_id, folder), **(overrides or {})}
    if env_kwargs:
        block["env_kwargs"] = {**(block.get("env_kwargs") or {}), **env_kwargs}
    experiment = Experiment(algo, env_id, dict(block))
    experiment.n_timesteps = _positive_int("n_timesteps", block.get("n_timesteps", 1_000_000))
    experiment.policy = str(block.get("policy", "MlpPolicy"))
    experiment.n_envs = _positive_int("n_envs", block.get("n_envs", 8))
    experiment.env_kwargs = dict(block.get("env_kwargs") or {})
    config = make_config(env_id, **experiment.env_kwargs)  # bad RoundupConfig fields fail here, with their names
    experiment.view = block_view(block.get("view"))
    if experiment.view is not None:
        experiment.view.bind(config)  # a view that cannot show this preset fails here

    kwargs = {k: _schedule(k, v) if k in SCHEDULE_KEYS else v for k, v in block.items() if k not in ZOO_KEYS}
    if "policy_kwargs" in kwargs:
        kwargs["policy_kwargs"] = policy_kwargs_value(kwargs["policy_kwargs"])
    if "train_freq" in kwargs and isinstance(kwargs["train_freq"], list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    noise = _action_noise(algo, block.get("noise_type"), block.get("noise_std"))
    if noise is not None:
        kwargs["action_noise"] = noise
    check_arguments(algo, kwargs)
    check_values(kwargs)  # (values SB3 takes and fails on mid-run, and policy kwargs the policy
    check_policy(algo, experiment.policy, kwargs.get("policy_kwargs"))  # does not take: before any run folder)
    experiment.algo_kwargs = kwargs
    return experiment


def block_view(value: Any) -> ReductionView | None:
    """The ``view`` key of a block as a view (``None``: none), a bad one a ``ValueError`` naming the key."""
    try:
        return parse_view(value)
    except (ValueError, TypeError) as err:
        raise ValueError(f"hyperparameter view={value!r} is invalid: {err}") from None


def _positive_int(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 1:
        raise ValueError(f"hyperparameter {key}={value!r} is invalid: must be a number >= 1")
    return int(value)


def _action_noise(algo: str, noise_type: Any, noise_std: Any) -> Any:
    if noise_type is None:
        if noise_std is not None:
            raise ValueError(f"hyperparameter noise_std={noise_std!r} needs a noise_type; allowed: {list(NOISE_TYPES)}")
        return None
    if algo not in OFF_POLICY:
        raise ValueError(f"hyperparameter noise_type={noise_type!r}: {algo} takes no action noise")
    if noise_type not in NOISE_TYPES:
        raise ValueError(f"hyperparameter noise_type={noise_type!r} is unknown; allowed: {list(NOISE_TYPES)}")
    std = 0.1 if noise_std is None else noise_std
    if isinstance(std, bool) or not isinstance(std, (int, float)) or std < 0:
        raise ValueError(f"hyperparameter noise_std={noise_std!r} is invalid: must be a number >= 0")
    kind = NormalActionNoise if noise_type == "normal" else OrnsteinUhlenbeckActionNoise
    return kind(np.zeros(1), std * np.ones(1))
