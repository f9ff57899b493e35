"""Training throughput: agent-steps per second of wall time, updates included, for GCMSA, MADDPG
and SB3's TD3 on roundup-3v1 (native view, 8 arenas), all in one run, plus where GCMSA's update
time goes. Writes the tables into ``BENCHMARKS.md`` between the ``train-throughput`` markers.

Same hyperparameters where they apply: learning rate 1e-3, batch 256, one gradient step per
VecEnv step (24 agent-steps), 1000 agent-steps of warm-up, gamma 0.95, TD3-style twin critics,
target smoothing and policy delay 2 for all three; GCMSA and MADDPG at their default sizes (critics of
about the same parameter count, benchmarks/model_sizes.py), TD3 with [64, 64] MLPs.

    python benchmarks/train_throughput.py            # full run, updates BENCHMARKS.md
    python benchmarks/train_throughput.py --quick    # short smoke run, prints only
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict

import numpy as np
import torch as th
from report import footer, publish, table
from stable_baselines3 import TD3
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecMonitor

from sb3_roundup import GCMSA, MADDPG, make_vec_env
from sb3_roundup.algorithms.base import frozen

SHARED = dict(learning_rate=1e-3, batch_size=256, train_freq=1, gradient_steps=1, learning_starts=1000, gamma=0.95, seed=0)


def build(name: str, n_envs: int):
    env = make_vec_env("roundup-3v1", n_envs=n_envs, seed=0)
    if name == "TD3":
        noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))
        return TD3("MlpPolicy", VecMonitor(env), policy_kwargs=dict(net_arch=[64, 64]), action_noise=noise, tau=0.01, **SHARED)
    if name == "MADDPG":
        return MADDPG("MlpPolicy", env, **SHARED)  # the default [192, 192]: a critic the size of GCMSA's
    return GCMSA("MlpPolicy", env, **SHARED)


def throughput(name: str, n_envs: int, steps: int) -> float:
    model = build(name, n_envs)
    model.learn(SHARED["learning_starts"] + 24 * 20)  # warm-up: buffer filled, first updates done
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - start)


def gcmsa_breakdown(repeats: int) -> dict[str, float]:
    """Milliseconds per gradient step in each phase of GCMSA's update (actor phase every policy_delay steps)."""
    model = build("GCMSA", 8)
    model.learn(SHARED["learning_starts"] + 24 * 20)
    logs: dict[str, list[float]] = defaultdict(list)
    phases = defaultdict(float)
    for _ in range(repeats):
        t0 = time.perf_counter()
        data = model.replay_buffer.sample(SHARED["batch_size"])
        t1 = time.perf_counter()
        target = model._td_target(data)
        t2 = time.perf_counter()
        critic_loss, critic_output = model._critic_loss(data, logs)
        t3 = time.perf_counter()
        model._optimise(model.critic, critic_loss)
        t4 = time.perf_counter()
        with frozen(model.critic):  # as train() does
            actor_loss = model._actor_loss(data, critic_output, logs)
            t5 = time.perf_counter()
            model._optimise(model.actor, actor_loss)
        t6 = time.perf_counter()
        del target
        phases["sample joint batch"] += t1 - t0
        phases["TD target (target actor + target critic)"] += t2 - t1
        phases["critic losses (includes a second TD target)"] += t3 - t2
        phases["critic backward + Adam"] += t4 - t3
        phases["actor losses (actor, one-pass Q_i, KLs; every 2nd step)"] += t5 - t4
        phases["actor backward + Adam (every 2nd step)"] += t6 - t5
    return {k: v * 1000 / repeats for k, v in phases.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=24_000, help="agent-steps timed per algorithm (default 24000)")
    parser.add_argument("--quick", action="store_true", help="2400 agent-steps each, print only")
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads (default 1, as every training run here: two runs share two cores)",
    )
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    steps = 2400 if args.quick else args.steps
    rates = {}
    for name in ("TD3", "MADDPG", "GCMSA"):
        print(f"{name} ...", file=sys.stderr)
        rates[name] = throughput(name, 8, steps)
    phases = gcmsa_breakdown(20 if args.quick else 100)

    lines = [
        f"Training throughput on roundup-3v1, native view with 8 arenas (24 slots), {steps:,} agent-steps timed "
        "after warm-up, agent-steps per second of wall time with updates:",
        "",
    ]
    header = ["algorithm", "agent-steps/s", "cost per agent-step vs MADDPG"]
    lines += table(header, [[name, f"{rate:,.0f}", f"{rates['MADDPG'] / rate:.2f}x"] for name, rate in rates.items()])
    lines += ["", "GCMSA's update, ms per gradient step by phase (batch 256 arenas x 3 agents):", ""]
    lines += table(["phase", "ms"], [[name, f"{ms:.2f}"] for name, ms in phases.items()])
    lines += footer(
        f"python benchmarks/train_throughput.py --steps {steps} --threads {args.threads}",
        f"torch {th.__version__} ({th.get_num_threads()} threads)",
    )
    publish(lines, "train-throughput", args.quick)


if __name__ == "__main__":
    main()
