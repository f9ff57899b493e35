"""Is GCMSA's goal cognition alive, and what do its consistency losses do? Variants of GCMSA, same
budget and seeds, on the easy setting or (``--setting full``) the full roundup-3v1 preset.

Each variant trains as ``benchmarks/easy_learning.py`` trains it (same arenas, warm-up, rate and
discount) and reports the success rate over 100 evaluation episodes with the cognition metrics
at the end of training: the latent spread (``train/latent_spread`` of the final model on a replay
batch: the standard deviation across the batch of the global cognition's mean, averaged over
latent dimensions; near 0 means one constant latent), and the last update's critic TCD, SCD and
local TCD (Eq. 26, 29, 30). Prints a markdown table; ``docs/algorithms.md``
quotes it.

    python benchmarks/cognition_ablation.py [--steps 36000] [--seeds 0 1 2]
    python benchmarks/cognition_ablation.py --setting full --steps 400000 --seeds 0 1 \\
        --variants GCMSA GCMSA-no-consistency
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import torch as th
from easy_learning import SETTINGS, VARIANTS, train

from sb3_roundup.evaluation import model_policy, run_episodes

#: The cognition variants of easy_learning.VARIANTS, and the default GCMSA.
COGNITION_VARIANTS = ["GCMSA", "GCMSA-no-consistency"]
METRICS = ("latent_spread", "tcd_loss", "scd_loss", "local_tcd_loss")  # the table's order


def final_latent_spread(model, batch_size: int = 256) -> float:
    """``train/latent_spread`` of the trained model, on one batch of its replay buffer. (The logger's
    value is the first update's after its last dump: diagnostics are computed once per row.)"""
    data = model.replay_buffer.sample(batch_size)
    with th.no_grad():
        cognition = model.critic(data.observations, data.actions).cognition
    return cognition.mean.std(dim=0).mean().item()


def run(name: str, seed: int, steps: int, setting: str) -> tuple[float, ...]:
    model, _ = train(name, seed, steps, setting)
    logged = model.logger.name_to_value
    success = run_episodes("roundup-3v1", model_policy(model), 100, seed=50_000, **SETTINGS[setting][0]).success_rate
    losses = (logged[f"train/{key}"] for key in METRICS if key != "latent_spread")
    return (success, final_latent_spread(model), *losses)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=36_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--setting", choices=sorted(SETTINGS), default="easy")
    parser.add_argument("--variants", nargs="+", default=COGNITION_VARIANTS, choices=["GCMSA", *VARIANTS])
    args = parser.parse_args()
    th.set_num_threads(1)
    print(
        f"| variant | success per seed | mean success | latent spread | critic TCD | SCD | local TCD | "
        f"({args.setting}, {args.steps:,} agent-steps)"
    )
    print("|---|---|---:|---:|---:|---:|---:|")
    for name in args.variants:
        results = np.array([run(name, seed, args.steps, args.setting) for seed in args.seeds])
        print(f"{name}: {results.tolist()}", file=sys.stderr)
        per_seed = " / ".join(f"{s:.2f}" for s in results[:, 0])
        means = results.mean(axis=0)
        print(f"| {name} | {per_seed} | {means[0]:.2f} | " + " | ".join(f"{m:.4f}" for m in means[1:]) + " |", flush=True)


if __name__ == "__main__":
    main()
