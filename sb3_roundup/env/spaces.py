"""The spaces every agent shares, and the validation of incoming actions."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from sb3_roundup.env.observation import ObservationLayout


def observation_space(layout: ObservationLayout) -> spaces.Box:
    """One agent's flat observation: ``layout.size`` values in [-1, 1]."""
    return spaces.Box(low=-1.0, high=1.0, shape=(layout.size,), dtype=np.float32)


def action_space() -> spaces.Box:
    """One agent's action: the heading rate as a fraction of ``max_turn_rate``."""
    return spaces.Box(low=-1.0, high=1.0, shape=(1,), dtype=np.float32)


def check_actions(actions: np.ndarray, n_slots: int) -> np.ndarray:
    """Validate ``n_slots`` heading-rate actions, shaped ``(n_slots,)`` or ``(n_slots, 1)``.

    Values outside [-1, 1] are clipped later (Eq. 13 bounds the heading rate); wrong shapes and
    NaN or infinite values raise ``ValueError``.

    :return: the actions as a float64 array ``(n_slots,)``.
    """
    actions = np.asarray(actions, dtype=np.float64)
    if actions.shape not in ((n_slots,), (n_slots, 1)):
        raise ValueError(
            f"actions have shape {actions.shape}; expected ({n_slots},) or ({n_slots}, 1), one heading rate per agent"
        )
    actions = actions.reshape(n_slots)
    if not np.isfinite(actions).all():
        bad = np.flatnonzero(~np.isfinite(actions)).tolist()
        raise ValueError(f"actions contain NaN or inf at agent slots {bad}; allowed: finite values in [-1, 1]")
    return actions
