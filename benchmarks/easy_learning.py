"""Short-budget learning: GCMSA, MADDPG and SB3's TD3, same budget and seeds, on the easy setting
or (``--setting full``) the full roundup-3v1 preset.

The easy setting (``sb3_roundup.env.config.EASY_SETTING``: a near-static target in a small open
arena, 50-step episodes) is where ``tests/test_learning.py`` checks that GCMSA learns. This runs
every algorithm for the same number of agent-steps on several seeds and reports the success rate
over 100 held-out evaluation episodes, with the training wall time. Prints a markdown table;
``docs/algorithms.md`` quotes it.

    python benchmarks/easy_learning.py [--steps 36000] [--seeds 0 1 2]
    python benchmarks/easy_learning.py --curve docs/img/easy-learning.png --seeds 0   # learning curves
    python benchmarks/easy_learning.py --setting full --steps 400000 --seeds 0 --algos GCMSA TD3
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecMonitor

from sb3_roundup import GCMSA, MADDPG, make_vec_env
from sb3_roundup.env.config import EASY_SETTING
from sb3_roundup.evaluation import model_policy, run_episodes

#: The two settings: the easy one (4 arenas) and the full roundup-3v1 preset (8 arenas).
SETTINGS = {"easy": (EASY_SETTING, 4, 2000), "full": ({}, 8, 5000)}


#: Variants of the defaults, by name: no consistency losses, and the earlier (smaller) sizes.
VARIANTS = {
    "GCMSA-no-consistency": (GCMSA, dict(alpha=0.0, lambda_scd=0.0, beta=0.0)),
    "GCMSA-small": (GCMSA, dict(policy_kwargs=dict(embed_dim=32, net_arch=[64]))),
    "MADDPG-small": (MADDPG, dict(policy_kwargs=dict(net_arch=[64, 64]))),
}


def train(name: str, seed: int, steps: int, setting: str = "easy", extra: dict | None = None):
    overrides, n_envs, learning_starts = SETTINGS[setting]
    overrides = {**overrides, **(extra or {})}
    env = make_vec_env("roundup-3v1", n_envs=n_envs, seed=seed, **overrides)
    shared = dict(seed=seed, learning_starts=learning_starts, gamma=0.95, learning_rate=1e-3)
    if name == "TD3":
        noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))
        model = TD3(
            "MlpPolicy", VecMonitor(env), policy_kwargs=dict(net_arch=[64, 64]), action_noise=noise, tau=0.01, **shared
        )
    elif name in VARIANTS:
        cls, kwargs = VARIANTS[name]
        model = cls("MlpPolicy", env, **kwargs, **shared)
    else:
        model = {"GCMSA": GCMSA, "MADDPG": MADDPG}[name]("MlpPolicy", env, **shared)
    start = time.perf_counter()
    model.learn(steps)
    return model, time.perf_counter() - start


def learning_curves(algos: list[str], seed: int, steps: int, every: int, path: str, setting: str) -> None:
    """Success over 50 evaluation episodes every ``every`` agent-steps, one line per algorithm, as a PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for name in algos:
        model, _ = train(name, seed, 0, setting)
        xs, ys = [0], [0.0]
        while model.num_timesteps < steps:
            model.learn(every, reset_num_timesteps=False)
            xs.append(model.num_timesteps)
            ys.append(run_episodes("roundup-3v1", model_policy(model), 50, seed=50_000, **SETTINGS[setting][0]).success_rate)
            print(name, xs[-1], ys[-1], flush=True)
        ax.plot(xs, ys, marker="o", label=name)
    ax.set_xlabel("agent-steps")
    ax.set_ylabel("success rate (50 episodes)")
    ax.set_title(f"{setting} setting, seed {seed}")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    print(f"wrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=36_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--algos", nargs="+", default=["GCMSA", "MADDPG", "TD3"], choices=["GCMSA", "MADDPG", "TD3", *VARIANTS]
    )
    parser.add_argument("--setting", choices=sorted(SETTINGS), default="easy", help="easy (default) or the full roundup-3v1")
    parser.add_argument(
        "--env-kwargs", type=json.loads, default={}, help="RoundupConfig overrides as JSON, e.g. '{\"reward_angle\": 0.05}'"
    )
    parser.add_argument("--curve", help="instead of the table, write learning curves (first seed) to this PNG")
    parser.add_argument("--every", type=int, default=6000, help="agent-steps between curve points")
    args = parser.parse_args()
    th.set_num_threads(1)
    if args.curve:
        learning_curves(args.algos, args.seeds[0], args.steps, args.every, args.curve, args.setting)
        return
    print(
        "| algorithm | success per seed | mean success | train time per seed (s) |",
        f"({args.setting}, {args.steps:,} agent-steps, overrides {args.env_kwargs})",
    )
    print("|---|---|---:|---:|")
    for name in args.algos:
        successes, times = [], []
        for seed in args.seeds:
            model, seconds = train(name, seed, args.steps, args.setting, args.env_kwargs)
            overrides = {**SETTINGS[args.setting][0], **args.env_kwargs}
            stats = run_episodes("roundup-3v1", model_policy(model), 100, seed=50_000, **overrides)
            successes.append(stats.success_rate)
            times.append(seconds)
        per_seed = " / ".join(f"{s:.2f}" for s in successes)
        print(f"| {name} | {per_seed} | {np.mean(successes):.2f} | {np.mean(times):.0f} |", flush=True)


if __name__ == "__main__":
    main()
