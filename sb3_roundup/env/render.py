"""Pictures of an episode in the style of the paper's Fig. 8-10.

UAVs are blue, targets red (hollow until detected, a dark red star once caught), obstacles black;
each body drags its trail;
dashed rings show the UAVs' detection range and each target's capture distance; the arena edge is
drawn in grey. A *trail* is the list of ``RoundupCore.snapshot()`` dicts of an episode.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from sb3_roundup.atomic import atomic_path
from sb3_roundup.env.config import RoundupConfig

Trail = Sequence[dict[str, np.ndarray]]

UAV_COLOR, TARGET_COLOR, CAUGHT_COLOR, OBSTACLE_COLOR = "tab:blue", "tab:red", "darkred", "black"


def _draw(fig: Figure, config: RoundupConfig, obstacle_pos: np.ndarray, trail: Trail, title: str | None) -> None:
    ax = fig.add_subplot(1, 1, 1)
    L = config.arena_size / 1000.0  # plots in km, as the paper's figures
    ax.add_patch(Rectangle((0, 0), L, L, fill=False, edgecolor="0.4", linewidth=1.5))
    for centre in obstacle_pos / 1000.0:
        ax.add_patch(Circle(centre, config.obstacle_radius / 1000.0, color=OBSTACLE_COLOR))
    uav = np.array([s["uav_pos"] for s in trail]) / 1000.0  # (T, N, 2)
    tgt = np.array([s["target_pos"] for s in trail]) / 1000.0  # (T, M, 2)
    last = trail[-1]
    for i in range(uav.shape[1]):
        ax.plot(uav[:, i, 0], uav[:, i, 1], color=UAV_COLOR, linewidth=1.0, alpha=0.7)
        ax.plot(*uav[0, i], marker="s", color=UAV_COLOR, markersize=4, alpha=0.6)
        ax.add_patch(
            Circle(uav[-1, i], config.detection_range / 1000.0, fill=False, linestyle=":", edgecolor=UAV_COLOR, alpha=0.4)
        )
        heading = last["uav_heading"][i]
        ax.plot(*uav[-1, i], marker=(3, 0, np.degrees(heading) - 90), color=UAV_COLOR, markersize=9)
    for j in range(tgt.shape[1]):
        color = CAUGHT_COLOR if last["caught"][j] else TARGET_COLOR
        ax.plot(tgt[:, j, 0], tgt[:, j, 1], color=color, linewidth=1.0, alpha=0.7)
        caught, known = last["caught"][j], last["known"][j]
        face = color if known else "none"  # hollow until some UAV has detected it
        ax.plot(*tgt[-1, j], marker="*" if caught else "o", color=color, markerfacecolor=face, markersize=11 if caught else 7)
        ax.add_patch(
            Circle(tgt[-1, j], config.capture_distance / 1000.0, fill=False, linestyle="--", edgecolor=color, alpha=0.6)
        )
    pad = 0.03 * L
    ax.set_xlim(-pad, L + pad)
    ax.set_ylim(-pad, L + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    ax.set_title(
        title or f"step {len(trail) - 1}: {int(last['caught'].sum())}/{len(last['caught'])} targets caught", fontsize=10
    )
    fig.tight_layout()


def frame(
    config: RoundupConfig, obstacle_pos: np.ndarray, trail: Trail, size_px: int = 480, title: str | None = None
) -> np.ndarray:
    """An RGB frame ``(size_px, size_px, 3)`` uint8 of the last snapshot with the trails so far."""
    fig = Figure(figsize=(size_px / 100, size_px / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    _draw(fig, config, obstacle_pos, trail, title)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def save_trajectory_plot(
    path: str | Path, config: RoundupConfig, obstacle_pos: np.ndarray, trail: Trail, title: str | None = None
) -> Path:
    """Write the whole episode's trajectories as a PNG (atomically: a partial file never appears)."""
    fig = Figure(figsize=(6, 6), dpi=120)
    FigureCanvasAgg(fig)
    _draw(fig, config, obstacle_pos, trail, title)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return Path(path)


def save_animation(
    path: str | Path, config: RoundupConfig, obstacle_pos: np.ndarray, trail: Trail, fps: int = 10, every: int = 1
) -> Path:
    """Write the episode as an animated GIF, one frame per ``every`` steps (atomically)."""
    import imageio.v2 as imageio

    indices = list(range(0, len(trail), every))
    if indices[-1] != len(trail) - 1:
        indices.append(len(trail) - 1)
    frames = [frame(config, obstacle_pos, trail[: t + 1], size_px=400) for t in indices]
    frames += [frames[-1]] * fps  # hold the last frame a second
    with atomic_path(path) as tmp:
        imageio.mimsave(tmp, frames, format="GIF", duration=1000 / fps, loop=0)
    return Path(path)


_window = None


def show(image: np.ndarray) -> None:
    """Show a frame in a matplotlib window (``render_mode="human"``)."""
    global _window
    import matplotlib.pyplot as plt

    if _window is None:
        plt.ion()
        _window = plt.imshow(image)
        plt.axis("off")
    else:
        _window.set_data(image)
    plt.pause(0.001)


def close_window() -> None:
    global _window
    if _window is not None:
        import matplotlib.pyplot as plt

        plt.close(_window.figure)
        _window = None
