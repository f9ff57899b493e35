"""Environment throughput: agent-steps per second under random actions, every view in one run.

Measures the PettingZoo ``ParallelEnv`` (one arena), the SuperSuit ``VecEnv`` and the native
``VecEnv`` at B = 1, 16, 256 and 4096 arenas, the native one also with info dicts at episode ends
only (``step_infos="episode_end"``, as training builds it), plus the bare batched core (step +
observations, no SB3 info dicts) to show where the native view's time goes. Writes the table, with the
ratios native / SuperSuit, into ``BENCHMARKS.md`` between the ``env-throughput`` markers.

    python benchmarks/env_throughput.py            # full run, updates BENCHMARKS.md
    python benchmarks/env_throughput.py --quick    # short smoke run, prints only
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from report import footer, publish, table

from sb3_roundup import make_vec_env, parallel_env
from sb3_roundup.env.config import make_config
from sb3_roundup.env.core import RoundupCore


def timed(step, agents_per_step: int, budget_s: float, min_steps: int = 3) -> float:
    """Agent-steps per second of ``step()`` called until ``budget_s`` has passed (at least ``min_steps``)."""
    step()  # warm-up
    n, start = 0, time.perf_counter()
    while n < min_steps or time.perf_counter() - start < budget_s:
        step()
        n += 1
    return n * agents_per_step / (time.perf_counter() - start)


def bench_parallel(scenario: str, budget: float) -> float:
    env = parallel_env(scenario)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step():
        if not env.agents:
            env.reset()
        env.step({a: rng.uniform(-1, 1, 1).astype(np.float32) for a in env.agents})

    return timed(step, env.config.n_uavs, budget)


def bench_vec(scenario: str, n_arenas: int, backend: str, budget: float, step_infos: str = "every_step") -> float:
    env = make_vec_env(scenario, n_envs=n_arenas, seed=0, backend=backend, step_infos=step_infos)
    env.reset()
    rng = np.random.default_rng(0)

    def step():
        env.step(rng.uniform(-1, 1, (env.num_envs, 1)).astype(np.float32))

    return timed(step, env.num_envs, budget)


def bench_core(scenario: str, n_arenas: int, budget: float) -> float:
    cfg = make_config(scenario)
    core = RoundupCore(cfg, n_arenas)
    core.reset_arenas(range(n_arenas), seeds=list(range(n_arenas)))
    rng = np.random.default_rng(0)

    def step():
        result = core.step(rng.uniform(-1, 1, (n_arenas, cfg.n_uavs)))
        core.observations()
        done = np.flatnonzero(result.terminated | result.truncated)
        if done.size:
            core.reset_arenas(done)

    return timed(step, n_arenas * cfg.n_uavs, budget)


def breakdown(scenario: str, n_arenas: int, steps: int = 100) -> dict[str, float]:
    """Milliseconds per native VecEnv step spent in each phase, at ``n_arenas`` arenas."""
    env = make_vec_env(scenario, n_envs=n_arenas, seed=0)
    env.reset()
    core, rng = env.core, np.random.default_rng(0)
    phases = {
        "simulator step": 0.0,
        "observations": 0.0,
        "info dicts": 0.0,
        "info dicts at episode ends only": 0.0,
        "whole VecEnv step": 0.0,
    }
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (env.num_envs, 1)).astype(np.float32)
        t0 = time.perf_counter()
        result = core.step(actions.reshape(n_arenas, -1).astype(np.float64))
        t1 = time.perf_counter()
        core.observations()
        t2 = time.perf_counter()
        core.slot_infos(result)
        t3 = time.perf_counter()
        core.slot_infos(result, every_step=False)
        t4 = time.perf_counter()
        env.step(actions)
        t5 = time.perf_counter()
        for name, dt in zip(phases, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
            phases[name] += dt * 1000 / steps
    return phases


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="roundup-3v1")
    parser.add_argument("--budget", type=float, default=3.0, help="seconds per measurement (default 3)")
    parser.add_argument("--quick", action="store_true", help="0.3 s per measurement, print only")
    args = parser.parse_args()
    budget = 0.3 if args.quick else args.budget
    sizes = (1, 16, 256, 4096)

    print(f"ParallelEnv ({args.scenario}) ...", file=sys.stderr)
    parallel = bench_parallel(args.scenario, budget)
    rows = []
    for b in sizes:
        print(f"B = {b} ...", file=sys.stderr)
        ss = bench_vec(args.scenario, b, "supersuit", budget)
        native = bench_vec(args.scenario, b, "native", budget)
        lean = bench_vec(args.scenario, b, "native", budget, step_infos="episode_end")
        core = bench_core(args.scenario, b, budget)
        rows.append((b, ss, native, lean, core))

    lines = [
        f"Environment throughput on {args.scenario}, random actions, agent-steps per second "
        f"(one agent acting for one step = 1). ParallelEnv (one arena, dict API): **{parallel:,.0f}**.",
        "",
    ]
    n = make_config(args.scenario).n_uavs
    header = [
        "arenas B",
        "slots",
        "SuperSuit VecEnv",
        "native VecEnv",
        "native / SuperSuit",
        "native, infos at episode ends",
        "bare core (no info dicts)",
    ]
    lines += table(
        header,
        [
            [f"{b}", f"{b * n}", f"{ss:,.0f}", f"{nat:,.0f}", f"{nat / ss:.1f}x", f"{lean:,.0f}", f"{c:,.0f}"]
            for b, ss, nat, lean, c in rows
        ],
    )
    phases = breakdown(args.scenario, sizes[-1])
    whole = phases["whole VecEnv step"]
    lines += [
        "",
        f"Where a native step's time goes at B = {sizes[-1]} (ms per step, phases timed separately; "
        "the whole step builds every slot's info dicts):",
        "",
    ]
    lines += table(["phase", "ms", "share"], [[name, f"{ms:.2f}", f"{ms / whole:.0%}"] for name, ms in phases.items()])
    lines += footer(f"python benchmarks/env_throughput.py --budget {budget:g}", f"numpy {np.__version__}")
    publish(lines, "env-throughput", args.quick)


if __name__ == "__main__":
    main()
