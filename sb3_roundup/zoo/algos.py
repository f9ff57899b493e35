"""The algorithms the zoo trains, by the names the command line uses, and the arguments each accepts."""

from __future__ import annotations

import inspect
from typing import Any

from sb3_contrib import TQC
from stable_baselines3 import DDPG, PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_roundup.algorithms import GCMSA, MADDPG

#: Every algorithm ``sb3-roundup train`` knows. GCMSA and MADDPG are centralised (joint replay of whole
#: arenas); the SB3 ones train on the same vectorised view as parameter-shared independent learners.
ALGOS: dict[str, type[BaseAlgorithm]] = {
    "gcmsa": GCMSA,
    "maddpg": MADDPG,
    "td3": TD3,
    "sac": SAC,
    "ddpg": DDPG,
    "ppo": PPO,
    "tqc": TQC,
}

#: Algorithms that take an ``action_noise`` (the zoo's ``noise_type`` / ``noise_std`` keys).
OFF_POLICY = ("gcmsa", "maddpg", "td3", "sac", "ddpg", "tqc")


def algo_class(name: str) -> type[BaseAlgorithm]:
    """The class of algorithm ``name``; an unknown name raises ``ValueError`` listing the known ones."""
    try:
        return ALGOS[name]
    except KeyError:
        raise ValueError(f"unknown algorithm {name!r}; allowed: {sorted(ALGOS)}") from None


def accepted_arguments(cls: type[BaseAlgorithm]) -> set[str]:
    """The keyword arguments ``cls(...)`` accepts, following ``**kwargs`` up the class hierarchy."""
    names: set[str] = set()
    for klass in cls.__mro__:
        if "__init__" not in vars(klass):
            continue
        parameters = inspect.signature(klass.__init__).parameters
        names |= {n for n, p in parameters.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
        if not any(p.kind is p.VAR_KEYWORD for p in parameters.values()):
            break
    return names - {"self", "policy", "env", "_init_setup_model"}


def check_arguments(name: str, kwargs: dict[str, Any]) -> None:
    """Refuse keyword arguments that algorithm ``name`` does not take, naming them and the allowed ones."""
    allowed = accepted_arguments(algo_class(name))
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise ValueError(f"unknown hyperparameter(s) {unknown} for {name}; allowed: {sorted(allowed)}")
