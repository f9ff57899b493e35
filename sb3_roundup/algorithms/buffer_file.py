"""Replay buffers saved as arrays (``.npz``), read back with no pickle in the way.

SB3's ``save_replay_buffer`` pickles the whole buffer object, and ``load_replay_buffer`` unpickles
whatever the file holds: a buffer file handed over by someone else (or swapped into a run folder)
runs code as the user who resumes. A buffer file here is a NumPy ``.npz`` archive read with
``np.load(allow_pickle=False)``: arrays and numbers only. It holds

* ``format``: :data:`FORMAT` (``sb3-roundup-replay-buffer``) and ``version``: :data:`VERSION`;
* ``kind``: ``JointReplayBuffer`` or ``ReplayBuffer``, and ``buffer_size``, ``n_envs``, ``pos``, ``full``
  (and ``n_agents`` for a joint buffer), each a 0-d array;
* ``observations``, ``next_observations``, ``actions``, ``rewards``, ``dones``, ``timeouts``: the
  rows written so far while the buffer has not wrapped (all of them once it has), as the buffer
  stores them, ``(rows, n_envs, ...)``.

It is loaded *into* the model's own buffer, which the model built from its own settings: the file
must be of the same kind and shape, or loading says which differs. A buffer pickled by an earlier
release (``.pkl``) is refused; :func:`convert_pickled_buffer` (``sb3-roundup convert-buffer FILE``)
turns one you trust into a ``.npz``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_roundup.algorithms.joint_buffer import JointReplayBuffer
from sb3_roundup.atomic import atomic_file

FORMAT = "sb3-roundup-replay-buffer"
VERSION = 1
#: The arrays of a buffer, one row per time step.
ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
_SCALARS = ("buffer_size", "n_envs", "pos", "full")


def convert_command(path: str | Path) -> str:
    """The command that converts a trusted pickled buffer at ``path`` into a ``.npz``."""
    return f"sb3-roundup convert-buffer {path}"


def refuse_pickle(path: Path, what: str = "replay buffer") -> ValueError:
    """The error for a pickled buffer: it is not read, and how to convert it if it is trusted."""
    return ValueError(
        f"{what} {path} is a pickle (written by sb3-roundup before buffers were .npz), which can run code when read: "
        f"if you trust it (say, your own run folder), convert it with `{convert_command(path)}` and run again"
    )


def save_buffer(buffer: ReplayBuffer, path: str | Path) -> Path:
    """Write ``buffer`` to ``path`` (``.npz``) atomically; returns the path."""
    if isinstance(buffer, ReplayBuffer) and type(buffer) not in (ReplayBuffer, JointReplayBuffer):
        raise ValueError(f"a {type(buffer).__name__} cannot be saved as arrays: only ReplayBuffer and JointReplayBuffer")
    if getattr(buffer, "optimize_memory_usage", False):
        raise ValueError("a replay buffer with optimize_memory_usage=True cannot be saved as arrays")
    rows = buffer.buffer_size if buffer.full else buffer.pos
    arrays: dict[str, Any] = {name: getattr(buffer, name)[:rows] for name in ARRAYS}
    arrays |= {name: np.asarray(getattr(buffer, name)) for name in _SCALARS}
    arrays |= {"format": np.asarray(FORMAT), "version": np.asarray(VERSION), "kind": np.asarray(type(buffer).__name__)}
    if isinstance(buffer, JointReplayBuffer):
        arrays["n_agents"] = np.asarray(buffer.n_agents)
    path = Path(path)
    with atomic_file(path) as file:
        np.savez(file, **arrays)
    return path


def load_buffer(model: OffPolicyAlgorithm, path: str | Path) -> None:
    """Fill ``model``'s replay buffer from the ``.npz`` at ``path`` (no pickle is read).

    :raises ValueError: for a pickled buffer (with the command that converts a trusted one), a file
        that is not a buffer of this format, or one of another kind or shape than the model's buffer.
    """
    path = Path(path)
    if path.suffix == ".pkl":
        raise refuse_pickle(path)
    if not path.is_file():
        raise ValueError(f"replay buffer {path} does not exist")
    buffer = model.replay_buffer
    if buffer is None:
        raise ValueError(f"replay buffer {path}: the model has no replay buffer to load it into")
    try:
        with np.load(path, allow_pickle=False) as data:
            _fill(buffer, {name: data[name] for name in data.files}, path)
    except ValueError as err:
        if str(err).startswith(f"replay buffer {path}"):
            raise
        raise ValueError(f"replay buffer {path} cannot be read as arrays: {err}") from None
    except (OSError, EOFError, KeyError) as err:  # a truncated or foreign file
        raise ValueError(f"replay buffer {path} cannot be read: {type(err).__name__}: {err}") from None


def _fill(buffer: ReplayBuffer, data: dict[str, np.ndarray], path: Path) -> None:
    """Check ``data`` against ``buffer`` and copy its rows in."""

    def bad(why: str) -> ValueError:
        return ValueError(f"replay buffer {path} {why}")

    if "format" not in data or str(data["format"]) != FORMAT:
        raise bad(f"is not an sb3-roundup replay buffer (no format {FORMAT!r})")
    if int(data["version"]) != VERSION:
        raise bad(f"has format version {int(data['version'])}; this release reads version {VERSION}")
    missing = sorted((set(ARRAYS) | set(_SCALARS)) - set(data))
    if missing:
        raise bad(f"lacks {missing}")
    kind = str(data["kind"])
    if kind != type(buffer).__name__:
        raise bad(f"holds a {kind}; the model's buffer is a {type(buffer).__name__}")
    for name in ("buffer_size", "n_envs", *(("n_agents",) if isinstance(buffer, JointReplayBuffer) else ())):
        if int(data[name]) != int(getattr(buffer, name)):
            raise bad(f"has {name}={int(data[name])}; the model's buffer has {name}={int(getattr(buffer, name))}")
    pos, full = int(data["pos"]), bool(data["full"])
    rows = buffer.buffer_size if full else pos
    if not 0 <= pos <= buffer.buffer_size:
        raise bad(f"has pos={pos} outside its {buffer.buffer_size} rows")
    for name in ARRAYS:
        target, saved = getattr(buffer, name), data[name]
        if saved.shape != (rows, *target.shape[1:]):
            raise bad(f"has {name} of shape {saved.shape}; expected {(rows, *target.shape[1:])}")
    for name in ARRAYS:
        target = getattr(buffer, name)
        target[:rows] = data[name]
        target[rows:] = 0
    buffer.pos, buffer.full = pos, full


def convert_pickled_buffer(source: str | Path, target: str | Path | None = None, overwrite: bool = False) -> Path:
    """Unpickle the buffer at ``source`` (a ``.pkl`` of SB3's ``save_replay_buffer``) and write it as a
    ``.npz`` (default: beside it, same name). This runs the pickle: do it only for a file you trust.

    :raises ValueError: if the target exists (without ``overwrite``) or the pickle is not a replay buffer.
    """
    from stable_baselines3.common.save_util import load_from_pkl

    source = Path(source)
    target = Path(target) if target is not None else source.with_suffix(".npz")
    if not source.is_file():
        raise ValueError(f"convert-buffer: {source} does not exist")
    if target.exists() and not overwrite:
        raise ValueError(f"convert-buffer: {target} already exists; pass --overwrite to replace it")
    try:
        buffer = load_from_pkl(source)
    except Exception as err:  # noqa: BLE001 - a truncated or foreign pickle fails in many ways
        raise ValueError(f"convert-buffer: {source} cannot be unpickled: {type(err).__name__}: {err}") from None
    if not isinstance(buffer, ReplayBuffer):
        raise ValueError(f"convert-buffer: {source} holds a {type(buffer).__name__}, not a replay buffer")
    return save_buffer(buffer, target)
