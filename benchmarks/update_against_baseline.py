"""GCMSA's milliseconds per update in this tree against a baseline commit's, in one run, in turns.

``REF`` is checked out (its ``sb3_roundup`` package only) into a temporary folder. Two worker
processes, one importing the baseline's package and one this tree's, each build GCMSA as
``benchmarks/train_throughput.py`` does (roundup-3v1, 8 arenas, batch 256 arenas, warmed up) and,
in turns, time ``--updates`` calls of ``train`` at a time; the ratio is the median over the turns
of this tree's time over the baseline's, so that a change in the machine's load falls on both.
Each worker also counts its update's FLOPs (``FlopCounterMode``), so the share of the machine's
matmul rate is given for both.

    python benchmarks/update_against_baseline.py --baseline 72fdeaa^            # updates BENCHMARKS.md
    python benchmarks/update_against_baseline.py --baseline 72fdeaa^ --quick    # print only
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

#: What each worker runs: the public API only, so that an older package runs it too. It builds
#: GCMSA with the hyperparameters given as JSON in its first argument, and answers each line "N" on
#: stdin with the milliseconds per update of N updates, and "profile N" with the share of N
#: updates' operator time (``torch.profiler``) spent in matrix products.
WORKER = r"""
import json, sys, time
import torch as th
from torch.utils.flop_counter import FlopCounterMode
from sb3_roundup import GCMSA, make_vec_env
th.set_num_threads(1)
shared = json.loads(sys.argv[1])
model = GCMSA("MlpPolicy", make_vec_env("roundup-3v1", n_envs=8, seed=0), **shared)
model.learn(shared["learning_starts"] + model.env.num_envs * 20)
with FlopCounterMode(display=False) as counter:
    model.train(2, shared["batch_size"])
print(counter.get_total_flops() / 2, flush=True)
for line in sys.stdin:
    if line.startswith("profile"):
        from torch.profiler import profile, ProfilerActivity
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            model.train(int(line.split()[1]), shared["batch_size"])
        events = prof.key_averages()
        products = sum(e.self_cpu_time_total for e in events if e.key in ("aten::mm", "aten::addmm", "aten::bmm"))
        print(products / sum(e.self_cpu_time_total for e in events), flush=True)
        continue
    start = time.perf_counter()
    model.train(int(line), shared["batch_size"])
    print((time.perf_counter() - start) * 1000 / int(line), flush=True)
"""


def resolve(ref: str) -> str:
    """``ref``'s short commit hash; a ``SystemExit`` naming it if this repository has no such commit."""
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", f"{ref}^{{commit}}"], capture_output=True, text=True)
    if commit.returncode:
        raise SystemExit(f"--baseline {ref!r}: not a commit of {ROOT} ({commit.stderr.strip()})")
    return commit.stdout.strip()


def checkout(ref: str, folder: Path) -> str:
    """Write ``ref``'s ``sb3_roundup`` package into ``folder``; return the commit's short hash."""
    commit = resolve(ref)
    archive = subprocess.run(["git", "-C", ROOT, "archive", commit, "sb3_roundup"], capture_output=True, check=True)
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
        tar.extractall(folder, filter="data")
    return commit


class Worker:
    """A child process with ``package_root`` first on its path, timing updates on request."""

    def __init__(self, package_root: Path, shared: dict[str, Any]) -> None:
        env = {**os.environ, "PYTHONPATH": str(package_root), "OMP_NUM_THREADS": "1"}
        self.process = subprocess.Popen(
            [sys.executable, "-c", WORKER, json.dumps(shared)],
            env=env,
            cwd=package_root,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        self.flops = float(self._read())

    def _read(self) -> str:
        line = self.process.stdout.readline()  # type: ignore[union-attr]
        if not line:
            raise SystemExit(f"a worker stopped (exit status {self.process.wait()}); its error is above")
        return line

    def ask(self, line: str) -> float:
        self.process.stdin.write(f"{line}\n")  # type: ignore[union-attr]
        self.process.stdin.flush()  # type: ignore[union-attr]
        return float(self._read())

    def time(self, updates: int) -> float:
        return self.ask(str(updates))

    def close(self) -> None:
        self.process.stdin.close()  # type: ignore[union-attr]
        self.process.wait()


def compare(
    ref: str, rounds: int, updates: int, shared: dict[str, Any]
) -> tuple[str, dict[str, float], dict[str, float], dict[str, float], float]:
    """Baseline's commit; each side's median ms per update, FLOPs per update and share of its
    operator time in matrix products (GCMSA with the hyperparameters ``shared``); and the median
    ratio over the turns."""
    with tempfile.TemporaryDirectory(prefix="baseline-") as folder:
        commit = checkout(ref, Path(folder))
        workers = {f"baseline {commit}": Worker(Path(folder), shared), "this tree": Worker(ROOT, shared)}
        try:
            times: dict[str, list[float]] = {name: [] for name in workers}
            for worker in workers.values():
                worker.time(max(updates // 4, 1))  # (first calls: allocations, caches)
            for _ in range(rounds):
                for name, worker in workers.items():
                    times[name].append(worker.time(updates))
            products = {name: worker.ask(f"profile {updates}") for name, worker in workers.items()}
        finally:
            for worker in workers.values():
                worker.close()
    base, mine = times.values()
    ratio = statistics.median(m / b for m, b in zip(mine, base, strict=True))
    medians = {k: statistics.median(v) for k, v in times.items()}
    return commit, medians, {k: w.flops for k, w in workers.items()}, products, ratio


def baseline_report(ref: str, rounds: int, updates: int, rate: float, shared: dict[str, Any]) -> list[str]:
    """The comparison with ``ref`` as markdown lines: each tree's FLOPs, ms per update and share of ``rate``
    (GFLOP/s), and the median ratio over the turns."""
    from report import table

    commit, ms, flops, products, ratio = compare(ref, rounds, updates, shared)
    lines = [
        f"GCMSA's update against the baseline commit {commit} (`--baseline {ref}`): roundup-3v1, 8 arenas, "
        f"batch {shared['batch_size']} arenas, one torch thread, each tree in its own process, {updates} updates "
        f"per turn, {rounds} turns; this machine's float32 512x512 matmul rate {rate:.0f} GFLOP/s:",
        "",
    ]
    rows = [[name, f"{flops[name] / 1e6:.0f}", f"{ms[name]:.1f}", f"{flops[name] / ms[name] / 1e6 / rate:.0%}"] for name in ms]
    rows = [[*row, f"{products[name]:.0%}"] for row, name in zip(rows, ms, strict=True)]
    header = ["tree", "MFLOP per update", "ms per update", "share of the matmul rate", "time in matrix products"]
    lines += table(header, rows)
    floor = flops["this tree"] / rate / 1e6
    lines += [
        "",
        f"At the full matmul rate this tree's FLOPs alone would take {floor:.1f} ms per update "
        f"({floor / ms['this tree']:.0%} of its time).",
    ]
    return [*lines, "", f"This tree's time per update over the baseline's, median over the turns: **{ratio:.2f}x**."]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", required=True, metavar="REF", help="the commit to compare with, e.g. 72fdeaa^")
    parser.add_argument("--rounds", type=int, default=8, help="turns of each side (default 8)")
    parser.add_argument("--updates", type=int, default=40, help="updates timed per turn (default 40)")
    parser.add_argument("--quick", action="store_true", help="2 turns of 10 updates, print only")
    args = parser.parse_args()
    if args.rounds < 1 or args.updates < 1:
        parser.error("--rounds and --updates must be >= 1")
    resolve(args.baseline)
    import torch as th
    from report import footer, publish  # (after the argument checks: these import torch)
    from update_settings import SHARED, matmul_rate

    th.set_num_threads(1)
    rounds, updates = (2, 10) if args.quick else (args.rounds, args.updates)
    lines = baseline_report(args.baseline, rounds, updates, matmul_rate(), SHARED)
    command = " ".join(["python benchmarks/update_against_baseline.py", *sys.argv[1:]])
    lines += footer(command, f"torch {th.__version__} (1 thread)")
    publish(lines, "update-vs-baseline", args.quick)


if __name__ == "__main__":
    main()
