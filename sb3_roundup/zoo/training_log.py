"""The training log of a run: SB3's logged metrics (``train/td_loss``, ``train/latent_spread``, ...)
written to ``<k>.progress.csv`` in the run folder, one file per session as the monitor logs are, so
a resumed run adds a file and never rewrites an earlier one (an ended session's file is gzipped to
``<k>.progress.csv.gz``; both are read); and a plot of chosen metrics over
training, one panel per metric and one line per run (``sb3-roundup plot --metrics``).
"""

from __future__ import annotations

import csv
import gzip
import io
import math
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import CSVOutputFormat

from sb3_roundup.atomic import atomic_path

#: The metrics that show whether GCMSA's goal cognition is alive (docs/algorithms.md, "Logged metrics").
COGNITION_METRICS = ("train/latent_spread", "train/tcd_loss", "train/scd_loss", "train/local_tcd_loss")
STEPS = "time/total_timesteps"


class TrainingLogCallback(BaseCallback):
    """Adds a CSV output to the model's logger for one training session: ``<run>/<k>.progress.csv``."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path
        self._output: CSVOutputFormat | None = None

    def _on_training_start(self) -> None:
        self._output = CSVOutputFormat(str(self.path))
        self.model.logger.output_formats.append(self._output)

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        self.close()

    def close(self) -> None:
        """Flush and close the session's file and leave the logger (again: a no-op)."""
        if self._output is not None:
            self.model.logger.output_formats.remove(self._output)
            self._output.close()
            self._output = None


def session_index(path: Path) -> int:
    """k of ``<k>.progress.csv`` (or ``.csv.gz``)."""
    return int(path.name.split(".", 1)[0])


def read_csv_text(path: Path) -> str:
    """A log's text, from ``.csv`` or gzipped ``.csv.gz``."""
    data = path.read_bytes()
    return (gzip.decompress(data) if path.suffix == ".gz" else data).decode()


def progress_files(run: str | Path) -> list[Path]:
    """A run's ``<k>.progress.csv`` (or ``.csv.gz``) files, in session order.

    :raises ValueError: for a run without any.
    """
    files = sorted([*Path(run).glob("*.progress.csv"), *Path(run).glob("*.progress.csv.gz")], key=session_index)
    if not files:
        raise ValueError(f"{run} has no <k>.progress.csv: not a run folder, or trained before runs kept a training log")
    return files


def read_training_log(run: str | Path) -> dict[str, np.ndarray]:
    """Every session's logged metrics of a run, in order, as columns (NaN where a row lacks a key)."""
    files = progress_files(run)
    rows: list[dict[str, str]] = []
    for path in files:
        rows += list(csv.DictReader(io.StringIO(read_csv_text(path), newline="")))
    keys = sorted({key for row in rows for key in row})

    def number(text: str | None) -> float:
        try:
            return float(text) if text not in (None, "") else math.nan
        except ValueError:
            return math.nan

    return {key: np.array([number(row.get(key)) for row in rows]) for key in keys}


def wall_clock(run: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``(agent-steps, wall seconds)`` of a run's training log rows, the seconds counted over all its
    sessions: each session's ``time/time_elapsed`` (SB3's, from that session's start) after the ended
    sessions' last. A run that starts from another's model begins at that model's agent-steps.

    :raises ValueError: for a run without a training log, or one that logged no ``time/time_elapsed``.
    """
    files = progress_files(run)
    steps: list[float] = []
    seconds: list[float] = []
    offset = 0.0
    for path in files:
        rows = list(csv.DictReader(io.StringIO(read_csv_text(path), newline="")))
        timed = [(float(r[STEPS]), float(r["time/time_elapsed"])) for r in rows if r.get(STEPS) and r.get("time/time_elapsed")]
        steps += [step for step, _ in timed]
        seconds += [offset + elapsed for _, elapsed in timed]
        offset = seconds[-1] if seconds else offset
    if not steps:
        raise ValueError(f"{run}'s training log has no time/time_elapsed rows")
    return np.array(steps), np.array(seconds)


def plot_metrics(runs: list[str | Path], metrics: list[str], out: str | Path) -> Path:
    """One panel per metric over agent-steps, one line per run, as a PNG at ``out``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    logs = {Path(run): read_training_log(run) for run in runs}
    for run, log in logs.items():
        missing = [m for m in metrics if m not in log]
        if missing:
            raise ValueError(f"{run} logged no {missing}; it logged {sorted(k for k in log if k != STEPS)}")
    unique_names = len({run.name for run in logs}) == len(logs)
    cols = min(2, len(metrics))
    rows = math.ceil(len(metrics) / cols)
    fig = Figure(figsize=(5.2 * cols, 3.4 * rows), dpi=120)
    FigureCanvasAgg(fig)
    for j, metric in enumerate(metrics):
        ax = fig.add_subplot(rows, cols, j + 1)
        for run, log in logs.items():
            keep = ~np.isnan(log[metric])
            ax.plot(log[STEPS][keep], log[metric][keep], linewidth=1, label=run.name if unique_names else str(run))
        ax.set_xlabel("agent-steps")
        ax.set_title(metric, fontsize=9)
        ax.set_yscale("log")  # the KL terms span orders of magnitude; a collapse shows as a plunge
        ax.grid(alpha=0.3)
        if j == 0:
            ax.legend(fontsize=7)
    fig.tight_layout()
    out = Path(out)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png")
    return out
