"""Small batched geometry helpers shared by the simulator, the success test and the controller."""

from __future__ import annotations

import numpy as np

TWO_PI = 2 * np.pi


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi) (floor-based: numpy's float ``%`` is several times slower)."""
    angle = np.asarray(angle)
    return angle - TWO_PI * np.floor((angle + np.pi) / TWO_PI)


def reduce_small(ufunc: np.ufunc, array: np.ndarray, axis: int = -1) -> np.ndarray:
    """``ufunc.reduce`` along a short axis, as a loop over its entries.

    numpy reduces a tiny trailing axis (N agents, M targets) far slower than it combines whole
    arrays (BENCHMARKS.md), and these reductions sit in the simulator's hot path.
    """
    parts = np.moveaxis(np.asarray(array), axis, 0)
    result = parts[0]
    for part in parts[1:]:
        result = ufunc(result, part)
    return result


def norm(vectors: np.ndarray) -> np.ndarray:
    """Lengths ``(...)`` of 2-D vectors ``(..., 2)`` (faster than ``np.linalg.norm`` on small last axes)."""
    return np.hypot(vectors[..., 0], vectors[..., 1])


def nearest_wall_distance(position: np.ndarray, arena_size: float) -> np.ndarray:
    """Distance ``(...)`` from points ``(..., 2)`` to the nearest wall."""
    x, y = position[..., 0], position[..., 1]
    return np.minimum(np.minimum(x, arena_size - x), np.minimum(y, arena_size - y))


def wall_distances(position: np.ndarray, arena_size: float) -> np.ndarray:
    """Distances ``(..., 4)`` from points ``(..., 2)`` to the west, east, south and north walls."""
    x, y = position[..., 0], position[..., 1]
    return np.stack([x, arena_size - x, y, arena_size - y], axis=-1)


def push_out_of_discs(position: np.ndarray, centres: np.ndarray, clearance: float) -> tuple[np.ndarray, np.ndarray]:
    """Move points ``(B, K, 2)`` closer than ``clearance`` to a disc centre ``(B, O, 2)`` onto that circle.

    This is the emergency manoeuvre of Section 4.1 (a body never ends a step inside an obstacle),
    and what keeps a target from flying through a UAV. Discs are handled one after the other.

    :return: the corrected positions and a ``(B, K)`` mask of the points that were inside.
    """
    inside_any = np.zeros(position.shape[:-1], dtype=bool)
    for o in range(centres.shape[1]):  # a handful of discs at most
        offset = position - centres[:, None, o, :]
        dist = norm(offset)
        inside = dist < clearance
        if inside.any():
            unit = np.where(dist[..., None] > 1e-9, offset / np.maximum(dist, 1e-9)[..., None], np.array([1.0, 0.0]))
            position = np.where(inside[..., None], centres[:, None, o, :] + clearance * unit, position)
            inside_any |= inside
    return position, inside_any
