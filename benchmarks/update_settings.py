"""What the update benchmarks share: the off-policy settings they time, and the machine's yardstick."""

from __future__ import annotations

import time

import torch as th

#: The settings every timed update uses (roundup-3v1's scale: batch 256, one update per step).
SHARED = dict(learning_rate=1e-3, batch_size=256, train_freq=1, gradient_steps=1, learning_starts=1000, gamma=0.95, seed=0)


def matmul_rate(seconds: float = 1.0, size: int = 512) -> float:
    """The machine's float32 matrix product rate in GFLOP/s: ``size`` x ``size`` products in a loop
    for about ``seconds``, on the current torch threads; the yardstick for an update's share."""
    a, b = th.randn(size, size), th.randn(size, size)
    out = th.empty(size, size)
    th.mm(a, b, out=out)
    count, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        th.mm(a, b, out=out)
        count += 1
    return 2 * size**3 * count / elapsed / 1e9
