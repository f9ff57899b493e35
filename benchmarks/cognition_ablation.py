"""Does the goal cognition collapse? GCMSA with and without the target decoder, on the easy setting.

The KL terms (TCD, SCD, local TCD) are all minimised by giving every agent the same constant
latent. ``train/latent_spread`` (the standard deviation of the global cognition's mean across a
batch, averaged over latent dimensions) tells whether the latent still varies with the state.
This trains GCMSA twice, with the decoder that reads the target tokens back from the global
cognition (``decoder_coef=1``) and without it (``decoder_coef=0``), and reports the spread and the
success rate. Prints a markdown table; ``docs/algorithms.md`` quotes it.

    python benchmarks/cognition_ablation.py [--steps 60000] [--seeds 0 1]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import torch as th

from sb3_roundup import GCMSA, make_vec_env
from sb3_roundup.env.config import EASY_SETTING
from sb3_roundup.evaluation import model_policy, run_episodes

EASY_SCENARIO = "roundup-3v1"


def run(decoder: bool, seed: int, steps: int) -> tuple[float, float, float]:
    env = make_vec_env(EASY_SCENARIO, n_envs=4, seed=seed, **EASY_SETTING)
    model = GCMSA(
        "MlpPolicy",
        env,
        seed=seed,
        learning_starts=2000,
        decoder_coef=1.0 if decoder else 0.0,
    )
    model.learn(steps)
    spread = model.logger.name_to_value["train/latent_spread"]
    tcd = model.logger.name_to_value["train/tcd_loss"]
    success = run_episodes(EASY_SCENARIO, model_policy(model), 100, seed=50_000, **EASY_SETTING).success_rate
    return spread, tcd, success


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=60_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    args = parser.parse_args()
    th.set_num_threads(1)
    rows = []
    for decoder in (True, False):
        results = np.array([run(decoder, seed, args.steps) for seed in args.seeds])
        print(f"decoder={decoder}: {results.tolist()}", file=sys.stderr)
        rows.append((decoder, *results.mean(axis=0)))
    print(
        f"| decoder | latent spread | critic TCD | success (100 episodes) |  ({args.steps:,} agent-steps, seeds {args.seeds})"
    )
    print("|---|---:|---:|---:|")
    for decoder, spread, tcd, success in rows:
        print(f"| {'on' if decoder else 'off'} | {spread:.3f} | {tcd:.4f} | {success:.2f} |")


if __name__ == "__main__":
    main()
