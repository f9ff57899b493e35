"""From how many tokens the actor's attention should fold inside the updates (``FOLD_FROM_TOKENS``):
MADDPG and GCMSA with the fold from each threshold asked for, trained in turns in one process
(``train_throughput.timed_in_turns``), as the first table of ``train_throughput.py`` times them.
The GCMSA models are warmed up alike (same seed, same steps); only the threshold differs while
they train, so the difference is the fold's alone (the fold changes the update's arithmetic order, not what it
computes: ``tests/test_attention.py``). Writes the table into ``BENCHMARKS.md`` between the
``fold-threshold`` markers.

    python benchmarks/fold_threshold.py --env roundup-3v1 --thresholds 5 4   # roundup-3v1 has 4 tokens per UAV
"""

from __future__ import annotations

import argparse
import sys

import torch as th
from report import footer, publish, table
from train_throughput import timed_in_turns, warmed_up

import sb3_roundup.policies.attention as attention
from sb3_roundup.env.config import SCENARIOS


class FoldingFrom:
    """A model whose ``learn`` runs with ``FOLD_FROM_TOKENS`` set to ``tokens`` (and restored after)."""

    def __init__(self, model, tokens: int) -> None:
        self.model, self.tokens = model, tokens

    def learn(self, *args, **kwargs):
        kept, attention.FOLD_FROM_TOKENS = attention.FOLD_FROM_TOKENS, self.tokens
        try:
            return self.model.learn(*args, **kwargs)
        finally:
            attention.FOLD_FROM_TOKENS = kept


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="roundup-3v1", choices=sorted(SCENARIOS))
    parser.add_argument("--thresholds", type=int, nargs="+", default=[5, 4], help="FOLD_FROM_TOKENS values (default 5 4)")
    parser.add_argument("--steps", type=int, default=24_000, help="agent-steps timed per model (default 24000)")
    parser.add_argument("--rounds", type=int, default=6, help="turns each model is timed in (default 6)")
    parser.add_argument("--quick", action="store_true", help="2400 agent-steps each, print only")
    args = parser.parse_args()
    if any(tokens < 1 for tokens in args.thresholds):
        parser.error(f"--thresholds {args.thresholds} is invalid: each must be >= 1")
    th.set_num_threads(1)
    steps = 2400 if args.quick else args.steps
    print(f"{args.env}: MADDPG and GCMSA folding from {args.thresholds} tokens, in turns ...", file=sys.stderr)
    models = {"MADDPG": warmed_up("MADDPG", 8, args.env)}
    models |= {f"GCMSA, fold from {k} tokens": FoldingFrom(warmed_up("GCMSA", 8, args.env), k) for k in args.thresholds}
    rates, cost = timed_in_turns(models, steps, args.rounds)
    lines = [
        f"The fold's threshold on {args.env} (8 arenas, batch 256, one torch thread), {steps:,} agent-steps "
        f"per model in {args.rounds} turns; cost per agent-step against MADDPG's (median over the turns):",
        "",
    ]
    rows = [[name, f"{rates[name]:,.0f}", f"{cost[name]:.2f}x"] for name in models]
    lines += table(["model", "agent-steps/s", "cost per agent-step vs MADDPG"], rows)
    thresholds = " ".join(map(str, args.thresholds))
    lines += footer(
        f"python benchmarks/fold_threshold.py --env {args.env} --thresholds {thresholds} "
        f"--steps {steps} --rounds {args.rounds}",
        f"torch {th.__version__}",
    )
    publish(lines, "fold-threshold", args.quick)


if __name__ == "__main__":
    main()
