"""What each reward term is worth on a preset: the per-UAV, per-step mean of every unweighted term
of ``sb3_roundup/env/rewards.py`` under random play or the scripted controller, over three phases
of the episode (arenas that have ended are left out).

    python benchmarks/reward_terms.py --env roundup-3v1 roundup-6v2 --controller random

Used in docs/notebook/2026-12-15-roundup-6v2-from-scratch-and-curricula.md to compare how much of
the shaping moves with what a UAV does on each preset.
"""

from __future__ import annotations

import argparse

import numpy as np

from sb3_roundup.env.config import SCENARIOS, make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.scripted import ScriptedController
from sb3_roundup.evaluation import random_policy

PHASES = ((0, 20), (20, 100), (100, 200))


def term_means(env_id: str, controller: str, arenas: int, seed: int) -> dict[str, list[float]]:
    """Per term, its mean over running arenas and UAVs in each phase of ``PHASES`` (steps)."""
    config = make_config(env_id)
    core = RoundupCore(config, arenas)
    core.reset_arenas(range(arenas), seeds=[seed + k for k in range(arenas)])
    policy = ScriptedController(config) if controller == "scripted" else random_policy(seed)
    running = np.ones(arenas, dtype=bool)
    per_step: dict[str, list[float]] = {}
    for _ in range(config.max_steps):
        result = core.step(np.asarray(policy(core.observations()), dtype=np.float64).reshape(arenas, config.n_uavs))
        for name, values in result.reward_terms.items():
            per_step.setdefault(name, []).append(float(values[running].mean()) if running.any() else 0.0)
        running &= ~(result.terminated | result.truncated)
    return {name: [float(np.mean(values[a:b])) for a, b in PHASES] for name, values in per_step.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", nargs="+", default=["roundup-3v1", "roundup-6v2"], choices=sorted(SCENARIOS))
    parser.add_argument("--controller", default="random", choices=["random", "scripted"])
    parser.add_argument("--arenas", type=int, default=32)
    parser.add_argument("--seed", type=int, default=9_000_000)
    args = parser.parse_args()
    for env_id in args.env:
        means = term_means(env_id, args.controller, args.arenas, args.seed)
        print(f"\n{args.controller} on {env_id}, {args.arenas} arenas: mean per UAV and step of each unweighted term")
        print("| term | " + " | ".join(f"steps {a}-{b}" for a, b in PHASES) + " |")
        print("|---|" + "---:|" * len(PHASES))
        for name, values in means.items():
            print(f"| {name} | " + " | ".join(f"{v:.3f}" for v in values) + " |")


if __name__ == "__main__":
    main()
