"""Learning curves: a run's training-time evaluations (``evaluations.npz``) and the figures drawn from
them (the paper's Figs. 12-13 in ``compare``, ``sb3-roundup plot``, a shipped model's card)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sb3_roundup.atomic import atomic_path
from sb3_roundup.zoo.intervals import mean_interval
from sb3_roundup.zoo.training_log import wall_clock


def learning_curve(run: Path) -> dict[str, np.ndarray]:
    """A run's training-time evaluations: ``timesteps``, mean ``success``, ``team_reward`` and
    ``targets_caught`` at each (NaN in runs recorded before targets caught were kept), and
    ``wall_seconds``, the run's training wall time at each, read off its training log (NaN for a run
    without one). The wall time is the run's own: a curriculum's last stage counts from its own start."""
    with np.load(run / "evaluations.npz") as data:
        successes = data["successes"]
        caught = data["caught"] if "caught" in data.files else np.full(successes.shape, np.nan)
        timesteps = data["timesteps"]
        curve = {
            "timesteps": timesteps,
            "success": successes.mean(axis=-1),
            "team_reward": data["team_rewards"].mean(axis=-1),
            "targets_caught": caught.mean(axis=-1),
        }
    try:
        steps, seconds = wall_clock(run)
    except (ValueError, KeyError, OSError):
        curve["wall_seconds"] = np.full(timesteps.shape, np.nan)
    else:
        start = min(steps[0], timesteps[0]) if len(timesteps) else steps[0]
        curve["wall_seconds"] = np.interp(timesteps, np.r_[start, steps], np.r_[0.0, seconds])
    return curve


def _band(
    curves: list[dict[str, np.ndarray]], key: str, x: str = "timesteps"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95% interval over seeds at the evaluation steps every seed shares, placed at those
    steps (``x="timesteps"``) or at the seeds' mean of another per-evaluation key (``"wall_seconds"``)."""
    common = curves[0]["timesteps"]
    for c in curves[1:]:
        common = np.intersect1d(common, c["timesteps"])

    def at_common(name: str) -> np.ndarray:  # (seeds, points)
        return np.stack([c[name][np.searchsorted(c["timesteps"], common)] for c in curves])

    values = at_common(key)
    bands = np.array([mean_interval(values[:, j]) for j in range(len(common))]).reshape(-1, 3)
    position = common if x == "timesteps" else at_common(x).mean(axis=0)
    return position, bands[:, 0], bands[:, 1], bands[:, 2]


def plot_curves(
    path: Path,
    series: dict[str, list[dict[str, np.ndarray]]],
    key: str,
    ylabel: str,
    title: str,
    lines: dict[str, float] | None = None,
    x: str = "timesteps",
) -> Path:
    """One mean line and interval band per entry of ``series`` (label -> per-seed curves), as a PNG;
    ``lines``: labelled horizontal lines (a controller's success); ``x``: over agent-steps
    (``"timesteps"``) or over training wall time (``"wall_seconds"``, drawn in minutes)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for label, curves in series.items():
        steps, mean, low, high = _band(curves, key, x)
        steps = steps if x == "timesteps" else steps / 60.0
        ax.plot(steps, mean, marker="o", markersize=3, label=f"{label} ({len(curves)} seed{'s' * (len(curves) > 1)})")
        ax.fill_between(steps, low, high, alpha=0.2)
    for label, value in (lines or {}).items():
        ax.axhline(value, linestyle="--", color="grey", linewidth=1)
        ax.annotate(label, (0.01, value), xycoords=("axes fraction", "data"), fontsize=8, va="bottom", color="grey")
    ax.set_xlabel("agent-steps" if x == "timesteps" else "training wall time, min (mean over seeds)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path


def plot_paths(out: str | Path) -> tuple[Path, Path]:
    """The two files ``plot`` writes for ``out``: ``<stem>_success.png`` and ``<stem>_team_reward.png``."""
    out = Path(out)
    return out.with_name(f"{out.stem}_success{out.suffix}"), out.with_name(f"{out.stem}_team_reward{out.suffix}")


def plot_runs(runs: list[str | Path], out: str | Path) -> tuple[Path, Path]:
    """Learning curves of any runs (success and team reward over training), one line per run."""
    folders = [Path(r) for r in runs]
    for run in folders:
        if not (run / "evaluations.npz").exists():
            raise ValueError(f"{run} has no evaluations.npz: not a run folder, or no evaluation yet")
    unique_names = len({r.name for r in folders}) == len(folders)
    series = {(run.name if unique_names else str(run)): [learning_curve(run)] for run in folders}
    success, reward = plot_paths(out)
    plot_curves(success, series, "success", "success rate", "success over training")
    plot_curves(reward, series, "team_reward", "team reward", "team reward over training")
    return success, reward
