"""Where does a policy fail on a two-target preset: finding the targets, or rounding them up?

Plays ``--episodes`` validation episodes (episode k seeded 1,000,000 + k, ``sb3_roundup.protocol``)
of ``--env`` (with the RoundupConfig overrides of ``--env-kwargs``, as JSON) with each model given
(an ``ALGO:PATH`` pair, through ``--view`` if it plays through one) or with the scripted controller
(``scripted``), and sorts every episode by how many targets the team ever detected and how many it
rounded up. Per policy it prints the success rate, the share of episodes that found 0, 1, ...
targets, the share that failed with every target found (the roundup failed) and with one still
unfound (the search failed), what the roundup failures caught, and the median step at which the
first and the last target were found and each target was caught.

    python benchmarks/failure_modes.py scripted mappo:results/mappo/roundup-6v2_4/roundup-6v2.zip --env roundup-6v2
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from sb3_roundup.env.config import SCENARIOS, make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.scripted import ScriptedController
from sb3_roundup.evaluation import JointPolicy
from sb3_roundup.protocol import VALIDATION_SEED
from sb3_roundup.zoo.models import load_for_scenario, play_policy


def policy_of(spec: str, env_id: str, view: str | None, env_kwargs: dict[str, Any]) -> JointPolicy:
    """``scripted`` or ``ALGO:PATH`` as a joint policy on ``env_id`` (with ``env_kwargs``' overrides)."""
    config = make_config(env_id, **env_kwargs)
    if spec == "scripted":
        return ScriptedController(config)
    algo, sep, path = spec.partition(":")
    if not sep or not path:
        raise SystemExit(
            f"policy {spec!r}: expected 'scripted' or ALGO:PATH, e.g. mappo:results/mappo/roundup-6v2_4/roundup-6v2.zip"
        )
    return play_policy(load_for_scenario(algo, Path(path), env_id, env_kwargs, view=view), config, view)


def episode_events(
    policy: JointPolicy, env_id: str, episodes: int, env_kwargs: dict[str, Any]
) -> tuple[np.ndarray, np.ndarray]:
    """``(found, caught)``, each ``(episodes, M)``: the step at which each target was first detected
    and rounded up, -1 where it never was."""
    config = make_config(env_id, **env_kwargs)
    core = RoundupCore(config, episodes)
    core.reset_arenas(range(episodes), seeds=[VALIDATION_SEED + k for k in range(episodes)])
    found = np.where(core.known, 0, -1)
    caught = np.full((episodes, config.n_targets), -1)
    running = np.ones(episodes, dtype=bool)
    step = 0
    while running.any():
        result = core.step(np.asarray(policy(core.observations()), dtype=np.float64).reshape(episodes, config.n_uavs))
        step += 1
        found = np.where(core.known & (found < 0) & running[:, None], step, found)
        caught = np.where(core.caught & (caught < 0) & running[:, None], step, caught)
        running &= ~(result.terminated | result.truncated)
    return found, caught


def median_step(steps: np.ndarray) -> str:
    return f"{np.median(steps):.0f}" if steps.size else "-"


def report(name: str, found: np.ndarray, caught: np.ndarray) -> None:
    n_targets = found.shape[1]
    n_found, n_caught = (found >= 0).sum(axis=1), (caught >= 0).sum(axis=1)
    success = n_caught == n_targets
    roundup_failed = ~success & (n_found == n_targets)
    print(f"{name}")
    print(f"  success {success.mean():.2f}, targets rounded up per episode {n_caught.mean():.2f}")
    print("  episodes finding " + ", ".join(f"{k}: {(n_found == k).mean():.2f}" for k in range(n_targets + 1)))
    search_failed = ~success & ~roundup_failed
    print(f"  failed with every target found {roundup_failed.mean():.2f}, with one unfound {search_failed.mean():.2f}")
    if roundup_failed.any():
        shares = ", ".join(f"{k}: {(n_caught[roundup_failed] == k).mean():.2f}" for k in range(n_targets))
        print(f"  those with every target found caught {shares}")
    first = np.where(found >= 0, found, np.iinfo(found.dtype).max).min(axis=1)[n_found > 0]
    last = found[n_found == n_targets].max(axis=1)
    steps = f"first found {median_step(first)}, last found {median_step(last)}, caught {median_step(caught[caught >= 0])}"
    print(f"  median step: {steps}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+", help="'scripted' or ALGO:PATH (a model file)")
    parser.add_argument("--env", default="roundup-6v2", choices=sorted(SCENARIOS))
    parser.add_argument("--view", default=None, help="the view the models play through (e.g. as-4v1)")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--env-kwargs", type=json.loads, default={}, help="RoundupConfig overrides as JSON")
    args = parser.parse_args()
    for spec in args.policies:
        policy = policy_of(spec, args.env, args.view, args.env_kwargs)
        found, caught = episode_events(policy, args.env, args.episodes, args.env_kwargs)
        report(spec, found, caught)


if __name__ == "__main__":
    main()
