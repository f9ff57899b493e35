"""MAPPO's training with and without the attention's fold in its update (``MAPPO.train`` folds each
agent's attention over its own tokens, ``policies.attention.folding``): two models of the block of
``zoo/hyperparams/mappo.yml`` on each preset, built alike (same seed), one with the fold turned off
(``FOLD_FROM_TOKENS`` above any token count), trained in turns in one process, whole rollouts and
updates (``train_throughput.timed_in_turns``). The fold changes the update's arithmetic order, not what
it computes (``tests/test_mappo.py``). Writes the table into ``BENCHMARKS.md`` between the
``mappo-fold`` markers.

    python benchmarks/mappo_fold.py                    # roundup-3v1, 4v1, 6v2 and 8v2
    python benchmarks/mappo_fold.py --quick            # roundup-3v1, one rollout a turn, print only
"""

from __future__ import annotations

import argparse
import sys

import torch as th
from fold_threshold import FoldingFrom
from report import footer, publish, table
from stable_baselines3.common.vec_env import VecMonitor
from train_throughput import timed_in_turns

from sb3_roundup import MAPPO, make_vec_env
from sb3_roundup.env.config import SCENARIOS
from sb3_roundup.zoo.hyperparams import build_experiment

#: A threshold no preset reaches: every attention stays on the general path.
NEVER = 10**6


def built(env_id: str) -> MAPPO:
    """MAPPO as ``sb3-roundup train mappo --env ENV`` builds it, after one rollout and update."""
    experiment = build_experiment("mappo", env_id)
    env = VecMonitor(make_vec_env(env_id, n_envs=experiment.n_envs, seed=0, step_infos="episode_end"))
    model = MAPPO(experiment.policy, env, seed=0, **experiment.algo_kwargs)
    model.learn(model.n_steps * model.n_envs)
    return model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=sorted(SCENARIOS), choices=sorted(SCENARIOS))
    parser.add_argument("--rollouts", type=int, default=2, help="rollouts (each with its update) per turn (default 2)")
    parser.add_argument("--rounds", type=int, default=4, help="turns each model is timed in (default 4)")
    parser.add_argument("--quick", action="store_true", help="roundup-3v1, one rollout a turn, 2 turns, print only")
    args = parser.parse_args()
    if args.rollouts < 1 or args.rounds < 1:
        parser.error(f"--rollouts {args.rollouts} and --rounds {args.rounds} must be >= 1")
    envs, rollouts, rounds = (["roundup-3v1"], 1, 2) if args.quick else (args.envs, args.rollouts, args.rounds)
    th.set_num_threads(1)
    rows = []
    for env_id in envs:
        print(f"{env_id}: MAPPO with and without the fold, in turns ...", file=sys.stderr)
        models = {"general path": FoldingFrom(built(env_id), NEVER), "folded": built(env_id)}
        rollout = models["folded"].n_steps * models["folded"].n_envs
        rates, cost = timed_in_turns(models, rounds * rollouts * rollout, rounds)
        general, folded = rates["general path"], rates["folded"]
        rows.append([env_id, f"{general:,.0f}", f"{folded:,.0f}", f"{1 / cost['folded']:.2f}x"])
    lines = [
        f"MAPPO's training with and without the fold in its update, the block of `zoo/hyperparams/mappo.yml` "
        f"(64 arenas), one torch thread, {rollouts} rollout(s) with their updates per model in {rounds} turns; "
        "agent-steps per second of wall time, and the speed-up (median over the turns):",
        "",
    ]
    lines += table(["preset", "general path", "folded", "speed-up"], rows)
    lines += footer(
        f"python benchmarks/mappo_fold.py --envs {' '.join(envs)} --rollouts {rollouts} --rounds {rounds}",
        f"torch {th.__version__}",
    )
    publish(lines, "mappo-fold", args.quick)


if __name__ == "__main__":
    main()
