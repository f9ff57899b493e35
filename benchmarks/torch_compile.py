"""Whether ``torch.compile`` speeds up GCMSA's update on this machine: each piece of the update,
eager and compiled (inductor, static shapes), timed in the same process on the same batch.

The pieces: the critic's forward and backward (what the critic loss runs), the actor's forward and
backward (the actor loss), and the no-grad forwards of the target actor and target critic (the TD
target), all inside :func:`~sb3_roundup.policies.attention.folding` as ``train()`` runs them; then a
whole ``train()`` step eager against one whose target networks are compiled. Times are this
thread's CPU time (``time.thread_time``), not wall time: with one torch thread, a second process on
the machine then changes them far less than it changes wall time. Writes the table into
``BENCHMARKS.md`` between the ``torch-compile`` markers.

    python benchmarks/torch_compile.py            # full run, updates BENCHMARKS.md
    python benchmarks/torch_compile.py --quick    # fewer repeats, prints only
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

import numpy as np
import torch as th
from report import footer, publish, table
from train_throughput import warmed_up
from update_settings import SHARED

from sb3_roundup.policies.attention import folding


def cpu_ms(step: Callable[[], object], repeats: int, rounds: int) -> float:
    """Median over ``rounds`` of this thread's CPU milliseconds per call of ``step``, after 3 warm-up calls."""
    for _ in range(3):
        step()
    per_call = []
    for _ in range(rounds):
        start = time.thread_time()
        for _ in range(repeats):
            step()
        per_call.append((time.thread_time() - start) * 1000 / repeats)
    return float(np.median(per_call))


def compiled(function: Callable) -> Callable:
    return th.compile(function, dynamic=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer repeats, print only")
    args = parser.parse_args()
    th.set_num_threads(1)
    repeats, rounds = (5, 3) if args.quick else (20, 7)
    model = warmed_up("GCMSA", 8)
    data = model.replay_buffer.sample(SHARED["batch_size"])
    obs, actions = data.observations, data.actions

    def critic_step(forward: Callable) -> Callable[[], None]:
        def step() -> None:
            out = forward(obs, actions)
            (sum(q.mean() for q in out.q_values) + out.cognition.mean.square().mean()).backward()

        return step

    def actor_step(forward: Callable) -> Callable[[], None]:
        def step() -> None:
            out = forward(obs)
            (out.actions.square().mean() + out.cognition.mean.square().mean()).backward()

        return step

    def no_grad(forward: Callable, *inputs: th.Tensor) -> Callable[[], None]:
        def step() -> None:
            with th.no_grad():
                forward(*inputs, extras=False)

        return step

    pieces = {
        "critic forward + backward": (model.critic.forward, critic_step),
        "actor forward + backward": (model.actor.forward, actor_step),
        "target critic forward, no grad": (model.critic_target.forward, lambda f: no_grad(f, obs, actions)),
        "target actor forward, no grad": (model.actor_target.forward, lambda f: no_grad(f, obs)),
    }
    rows = []
    with folding(model._attentions):
        for name, (forward, make_step) in pieces.items():
            print(f"{name} ...", file=sys.stderr)
            eager_ms = cpu_ms(make_step(forward), repeats, rounds)
            compiled_ms = cpu_ms(make_step(compiled(forward)), repeats, rounds)
            rows.append([name, f"{eager_ms:.2f}", f"{compiled_ms:.2f}", f"{compiled_ms / eager_ms:.2f}x"])

    print("train() with compiled target networks ...", file=sys.stderr)
    targets = warmed_up("GCMSA", 8)
    for name in ("actor_target", "critic_target"):
        module = getattr(targets.policy, name)
        module.forward = compiled(module.forward)
    targets._create_aliases()
    eager_ms = cpu_ms(lambda: model.train(1, SHARED["batch_size"]), repeats, rounds)
    compiled_ms = cpu_ms(lambda: targets.train(1, SHARED["batch_size"]), repeats, rounds)
    rows.append(
        ["whole update, target networks compiled", f"{eager_ms:.2f}", f"{compiled_ms:.2f}", f"{compiled_ms / eager_ms:.2f}x"]
    )

    lines = [
        "GCMSA on roundup-3v1, batch 256 arenas x 3 agents, the update's pieces eager and under `torch.compile` "
        "(inductor, static shapes); milliseconds of this thread's CPU time per call, median over "
        f"{rounds} rounds of {repeats} calls, after 3 calls that compile:",
        "",
    ]
    lines += table(["piece", "eager ms", "compiled ms", "compiled / eager"], rows)
    lines += footer(
        "python benchmarks/torch_compile.py" + (" --quick" if args.quick else ""), f"torch {th.__version__} (1 thread)"
    )
    publish(lines, "torch-compile", args.quick)


if __name__ == "__main__":
    main()
