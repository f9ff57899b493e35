"""Training throughput: agent-steps per second of wall time, updates included, for GCMSA, MADDPG
and SB3's TD3 on roundup-3v1 (native view, 8 arenas), all in one run, where GCMSA's update time
goes (ms per update by phase, FLOPs per update and the share of the machine's matmul rate they
reach), and how GCMSA's and MADDPG's costs grow from 3 to 8 UAVs (the four presets). Writes the
tables into ``BENCHMARKS.md`` between the ``train-throughput`` markers.

The algorithms are timed in turns, a slice of each per round, so that a change in the machine's
load during the run falls on all of them alike; the ratios are the medians over the rounds.

Same hyperparameters where they apply: learning rate 1e-3, batch 256, one gradient step per
VecEnv step (24 agent-steps), 1000 agent-steps of warm-up, gamma 0.95, TD3-style twin critics,
target smoothing and policy delay 2 for all three; GCMSA and MADDPG at their default sizes (critics of
about the same parameter count, benchmarks/model_sizes.py), TD3 with [64, 64] MLPs.

    python benchmarks/train_throughput.py                       # full run, updates BENCHMARKS.md
    python benchmarks/train_throughput.py --baseline 72fdeaa^   # and GCMSA's update against that commit's
    python benchmarks/train_throughput.py --quick               # short smoke run, prints only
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
from torch.utils.flop_counter import FlopCounterMode
from update_against_baseline import baseline_report, resolve
from update_settings import SHARED, matmul_rate

from sb3_roundup import GCMSA, MADDPG, make_vec_env
from sb3_roundup.algorithms.base import frozen, polyak_update
from sb3_roundup.env.config import SCENARIOS
from sb3_roundup.policies.attention import folding
from sb3_roundup.zoo.algos import algo_class
from sb3_roundup.zoo.hyperparams import build_experiment


def build(name: str, n_envs: int, env_id: str = "roundup-3v1"):
    env = make_vec_env(env_id, n_envs=n_envs, seed=0)
    if name == "TD3":
        noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))
        return TD3("MlpPolicy", VecMonitor(env), policy_kwargs=dict(net_arch=[64, 64]), action_noise=noise, tau=0.01, **SHARED)
    if name == "MADDPG":
        return MADDPG("MlpPolicy", env, **SHARED)  # the default [192, 192]: a critic the size of GCMSA's
    return GCMSA("MlpPolicy", env, **SHARED)


def warmed_up(name: str, n_envs: int, env_id: str = "roundup-3v1"):
    """A model whose buffer holds the warm-up steps and which has made its first updates."""
    model = build(name, n_envs, env_id)
    model.learn(SHARED["learning_starts"] + model.env.num_envs * 20)
    return model


def recipe_model(algo: str):
    """``algo`` as ``sb3-roundup train ALGO --env roundup-3v1`` builds it: its tuned yml block."""
    experiment = build_experiment(algo, "roundup-3v1")
    env = make_vec_env("roundup-3v1", n_envs=experiment.n_envs, seed=0)
    env = env if algo in ("gcmsa", "maddpg") else VecMonitor(env)
    model = algo_class(algo)(experiment.policy, env, seed=0, **experiment.algo_kwargs)
    model.learn(experiment.algo_kwargs.get("learning_starts", 100) + env.num_envs * 20)
    return model, experiment


def timed_in_turns(models: dict, steps: int, rounds: int) -> tuple[dict[str, float], dict[str, float]]:
    """Train each model ``steps / rounds`` agent-steps per round, in turns; return each one's
    agent-steps per second over all rounds and the median over rounds of its cost per agent-step
    relative to the first model's."""
    seconds = {name: [] for name in models}
    for _ in range(rounds):
        for name, model in models.items():
            start = time.perf_counter()
            model.learn(steps // rounds, reset_num_timesteps=False)
            seconds[name].append(time.perf_counter() - start)
    first = next(iter(models))
    rates = {name: rounds * (steps // rounds) / sum(s) for name, s in seconds.items()}
    cost = {name: float(np.median(np.array(s) / np.array(seconds[first]))) for name, s in seconds.items()}
    return rates, cost


def scaling(rounds: int, updates: int) -> list[list[str]]:
    """Per preset: GCMSA's and MADDPG's milliseconds per gradient step (batch 256 arenas), GCMSA's
    without the attention's fold (``policies.attention.folding``), and each one's cost per agent-step
    of training, relative to roundup-3v1, with GCMSA's cost over MADDPG's."""
    rows, base = [], {}
    for env_id in SCENARIOS:
        models = {name: warmed_up(name, 8, env_id) for name in ("MADDPG", "GCMSA")}
        unfolded = warmed_up("GCMSA", 8, env_id)
        unfolded._attentions = []  # folding() then leaves every attention on the general path
        agents = models["GCMSA"].n_agents
        update_ms = {name: [] for name in [*models, "unfolded"]}
        for _ in range(rounds):
            for name, model in [*models.items(), ("unfolded", unfolded)]:
                start = time.perf_counter()
                model.train(updates // rounds, SHARED["batch_size"])
                update_ms[name].append((time.perf_counter() - start) * 1000 / (updates // rounds))
        rates, cost = timed_in_turns(models, 8 * agents * 60, rounds)
        ms = {name: float(np.median(v)) for name, v in update_ms.items()}
        per_step = {name: 1.0 / rate for name, rate in rates.items()}
        base = base or per_step
        rows.append(
            [
                env_id,
                str(agents),
                f"{ms['MADDPG']:.1f}",
                f"{ms['GCMSA']:.1f}",
                f"{ms['unfolded']:.1f}",
                f"{per_step['MADDPG'] / base['MADDPG']:.2f}x",
                f"{per_step['GCMSA'] / base['GCMSA']:.2f}x",
                f"{cost['GCMSA']:.2f}x",
            ]
        )
    return rows


def breakdown(name: str, repeats: int) -> dict[str, float]:
    """Milliseconds per gradient step in each phase of ``name``'s update, as ``train()`` runs it
    (the actor's phases every ``policy_delay`` steps, so they are averaged over all steps)."""
    model = warmed_up(name, 8)
    logs: dict[str, list] = defaultdict(list)
    phases: dict[str, float] = defaultdict(float)
    model.policy.set_training_mode(True)
    with folding(model._attentions):  # as train() does
        for step in range(repeats):
            t0 = time.perf_counter()
            data = model.replay_buffer.sample(SHARED["batch_size"])
            t1 = time.perf_counter()
            target = model._td_target(data)
            t2 = time.perf_counter()
            model._td_target = lambda _, target=target: target  # (the critic loss reuses the target timed above)
            critic_loss, critic_output = model._critic_loss(data, logs)
            del model._td_target
            t3 = time.perf_counter()
            model._optimise(model.critic, critic_loss)
            t4 = t5 = t6 = time.perf_counter()
            if step % model.policy_delay == 0:
                with frozen(model.critic):
                    actor_loss = model._actor_loss(data, critic_output, logs)
                    t5 = time.perf_counter()
                    model._optimise(model.actor, actor_loss)
                polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
                polyak_update(model.actor.parameters(), model.actor_target.parameters(), model.tau)
                t6 = time.perf_counter()
            phases["sample joint batch"] += t1 - t0
            phases["TD target (target actor + target critic)"] += t2 - t1
            phases["critic forward and losses"] += t3 - t2
            phases["critic backward + clip + Adam"] += t4 - t3
            phases["actor forward and losses (Q_i under mu(o_i))"] += t5 - t4
            phases["actor backward + clip + Adam, target updates"] += t6 - t5
    return {k: v * 1000 / repeats for k, v in phases.items()}


def update_cost(name: str, updates: int) -> tuple[float, float]:
    """``name``'s FLOPs per gradient step (counted by ``FlopCounterMode`` over two steps, one with the
    actor's) and its milliseconds per step over ``updates`` steps, both at batch 256 arenas."""
    model = warmed_up(name, 8)
    with FlopCounterMode(display=False) as counter:
        model.train(2, SHARED["batch_size"])
    start = time.perf_counter()
    model.train(updates, SHARED["batch_size"])
    return counter.get_total_flops() / 2, (time.perf_counter() - start) * 1000 / updates


def arithmetic_rows(updates: int) -> tuple[float, list[list[str]]]:
    """The matmul rate, and per algorithm: MFLOP per update, ms per update, GFLOP/s reached, share."""
    rate = matmul_rate()
    rows = []
    for name in ("GCMSA", "MADDPG"):
        flops, ms = update_cost(name, updates)
        reached = flops / ms / 1e6
        rows.append([name, f"{flops / 1e6:.0f}", f"{ms:.1f}", f"{reached:.1f}", f"{reached / rate:.0%}"])
    return rate, rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=24_000, help="agent-steps timed per algorithm (default 24000)")
    parser.add_argument("--rounds", type=int, default=4, help="turns each algorithm is timed in (default 4)")
    parser.add_argument("--quick", action="store_true", help="2400 agent-steps each, print only")
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads (default 1, as every training run here: two runs share two cores)",
    )
    parser.add_argument(
        "--baseline",
        metavar="REF",
        help="also time GCMSA's update against this commit's, in turns (benchmarks/update_against_baseline.py)",
    )
    args = parser.parse_args()
    if args.baseline:
        resolve(args.baseline)  # (a bad REF fails now, not after the rest of the benchmark)
    th.set_num_threads(args.threads)
    steps = 2400 if args.quick else args.steps
    print("roundup-3v1: MADDPG, GCMSA, TD3 in turns ...", file=sys.stderr)
    models = {name: warmed_up(name, 8) for name in ("MADDPG", "GCMSA", "TD3")}
    rates, cost = timed_in_turns(models, steps, args.rounds)
    del models
    print("the tuned recipes ...", file=sys.stderr)
    recipes = {algo.upper(): recipe_model(algo) for algo in ("maddpg", "gcmsa", "td3")}
    recipe_rates, recipe_cost = timed_in_turns({k: model for k, (model, _) in recipes.items()}, steps, args.rounds)
    recipe_rows = [
        [
            name,
            str(experiment.n_envs),
            str(experiment.algo_kwargs["batch_size"]),
            f"{recipe_rates[name]:,.0f}",
            f"{recipe_cost[name]:.2f}x",
            f"{experiment.n_timesteps / recipe_rates[name] / 60:.0f} min",
        ]
        for name, (_, experiment) in recipes.items()
    ]
    del recipes
    print("the updates by phase, their FLOPs and the matmul rate ...", file=sys.stderr)
    phases = {name: breakdown(name, 20 if args.quick else 100) for name in ("GCMSA", "MADDPG")}
    rate, arithmetic = arithmetic_rows(20 if args.quick else 100)
    print("3 to 8 UAVs ...", file=sys.stderr)
    grows = scaling(2 if args.quick else args.rounds, 20 if args.quick else 100)

    lines = [
        f"Training throughput on roundup-3v1, native view with 8 arenas (24 slots), {steps:,} agent-steps timed "
        f"after warm-up, timed in {args.rounds} turns; agent-steps per second of wall time with updates, and "
        "cost per agent-step against MADDPG's (median over the turns):",
        "",
    ]
    header = ["algorithm", "agent-steps/s", "cost per agent-step vs MADDPG"]
    lines += table(header, [[name, f"{rates[name]:,.0f}", f"{cost[name]:.2f}x"] for name in ("TD3", "MADDPG", "GCMSA")])
    lines += [
        "",
        "As `sb3-roundup train ALGO --env roundup-3v1` trains them, each with its tuned block of "
        "`zoo/hyperparams` (own arenas and batch; one gradient step per VecEnv step, so fewer arenas "
        "mean more updates per agent-step), timed in turns the same way:",
        "",
    ]
    header = ["recipe", "arenas", "batch", "agent-steps/s", "cost per agent-step vs MADDPG", "1.2M agent-steps at this rate"]
    lines += table(header, recipe_rows)
    lines += ["", "The update, ms per gradient step by phase (batch 256 arenas x 3 agents):", ""]
    rows = [[phase, *(f"{phases[name][phase]:.2f}" for name in phases)] for phase in phases["GCMSA"]]
    lines += table(["phase", *(f"{name} ms" for name in phases)], rows)
    lines += [
        "",
        "Arithmetic per update (FLOPs counted by `torch.utils.flop_counter.FlopCounterMode`, batch 256 arenas) "
        f"against this machine's float32 512x512 matmul rate on {th.get_num_threads()} thread(s), {rate:.0f} GFLOP/s:",
        "",
    ]
    header = ["algorithm", "MFLOP per update", "ms per update", "GFLOP/s reached", "share of the matmul rate"]
    lines += table(header, arithmetic)
    if args.baseline:
        print(f"GCMSA's update against {args.baseline} ...", file=sys.stderr)
        lines += ["", *baseline_report(args.baseline, *(2, 10) if args.quick else (8, 40), rate, SHARED)]
    lines += [
        "",
        "From 3 to 8 UAVs: the default networks on each preset, 8 arenas, batch 256 arenas, one gradient "
        "step per VecEnv step (so 8 x N agent-steps per update); ms per gradient step, cost per agent-step "
        "of training relative to roundup-3v1, and GCMSA's cost per agent-step over MADDPG's:",
        "",
    ]
    header = [
        "preset",
        "UAVs",
        "MADDPG ms/update",
        "GCMSA ms/update",
        "GCMSA without the fold",
        "MADDPG cost",
        "GCMSA cost",
        "GCMSA / MADDPG",
    ]
    lines += table(header, grows)
    baseline = f" --baseline {args.baseline}" if args.baseline else ""
    lines += footer(
        f"python benchmarks/train_throughput.py --steps {steps} --rounds {args.rounds} --threads {args.threads}{baseline}",
        f"torch {th.__version__} ({th.get_num_threads()} threads)",
    )
    publish(lines, "train-throughput", args.quick)


if __name__ == "__main__":
    main()
