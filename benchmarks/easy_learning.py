"""Short-budget learning on the easy setting: GCMSA, MADDPG and SB3's TD3, same budget and seeds.

The easy setting (``sb3_roundup.env.config.EASY_SETTING``: a near-static target in a small open
arena, 50-step episodes) is where ``tests/test_learning.py`` checks that GCMSA learns. This runs
every algorithm for the same number of agent-steps on several seeds and reports the success rate
over 100 held-out evaluation episodes, with the training wall time. Prints a markdown table;
``docs/algorithms.md`` quotes it.

    python benchmarks/easy_learning.py [--steps 36000] [--seeds 0 1 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecMonitor

from sb3_roundup import GCMSA, MADDPG, make_vec_env
from sb3_roundup.env.config import EASY_SETTING
from sb3_roundup.evaluation import model_policy, run_episodes


def train(name: str, seed: int, steps: int):
    env = make_vec_env("roundup-3v1", n_envs=4, seed=seed, **EASY_SETTING)
    shared = dict(seed=seed, learning_starts=2000, gamma=0.95, learning_rate=1e-3)
    if name == "TD3":
        noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))
        model = TD3(
            "MlpPolicy", VecMonitor(env), policy_kwargs=dict(net_arch=[64, 64]), action_noise=noise, tau=0.01, **shared
        )
    elif name == "GCMSA+decoder":
        model = GCMSA("MlpPolicy", env, decoder_coef=1.0, **shared)
    else:
        model = {"GCMSA": GCMSA, "MADDPG": MADDPG}[name]("MlpPolicy", env, **shared)
    start = time.perf_counter()
    model.learn(steps)
    return model, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=36_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--algos", nargs="+", default=["GCMSA", "GCMSA+decoder", "MADDPG", "TD3"])
    args = parser.parse_args()
    th.set_num_threads(1)
    print(f"| algorithm | success per seed | mean success | train time per seed (s) |  ({args.steps:,} agent-steps)")
    print("|---|---|---:|---:|")
    for name in args.algos:
        successes, times = [], []
        for seed in args.seeds:
            model, seconds = train(name, seed, args.steps)
            stats = run_episodes("roundup-3v1", model_policy(model), 100, seed=50_000, **EASY_SETTING)
            successes.append(stats.success_rate)
            times.append(seconds)
        per_seed = " / ".join(f"{s:.2f}" for s in successes)
        print(f"| {name} | {per_seed} | {np.mean(successes):.2f} | {np.mean(times):.0f} |", flush=True)


if __name__ == "__main__":
    main()
