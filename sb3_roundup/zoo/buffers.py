"""``sb3-roundup convert-buffer``: a replay buffer pickled by an earlier release, turned into arrays.

Checkpoints of earlier releases kept their replay buffer as a pickle (``rl_model_replay_buffer_<steps>_steps.pkl``),
which can run code when read; this release writes and reads ``.npz`` arrays only
(:mod:`sb3_roundup.algorithms.buffer_file`) and refuses a ``.pkl``. Converting runs the pickle, once,
for a file you trust (one your own ``train`` wrote). When the file is the buffer a run's
``checkpoints/latest.yml`` names, ``latest.yml`` then names the ``.npz``, so that ``--resume`` reads it;
the ``.pkl`` is left where it is, and the next resume removes it with the run's other leftovers.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from sb3_roundup.algorithms.buffer_file import convert_pickled_buffer
from sb3_roundup.atomic import atomic_file
from sb3_roundup.zoo.callbacks import LATEST, read_latest


def convert_buffer(source: str | Path, overwrite: bool = False) -> tuple[Path, bool]:
    """Convert the pickled buffer at ``source`` into ``<same name>.npz`` beside it; return that path and
    whether the run's ``latest.yml`` now names it.

    :raises ValueError: if ``source`` is not a ``.pkl``, the ``.npz`` exists (without ``overwrite``), or the
        pickle is not a replay buffer.
    """
    source = Path(source)
    if source.suffix != ".pkl":
        raise ValueError(f"convert-buffer: {source} is not a pickled buffer (.pkl); a .npz buffer needs no conversion")
    target = convert_pickled_buffer(source, overwrite=overwrite)
    latest = read_latest(source.parent) if (source.parent / LATEST).is_file() else None
    if isinstance(latest, dict) and latest.get("replay_buffer") == source.name:
        with atomic_file(source.parent / LATEST, mode="w") as file:
            yaml.safe_dump({**latest, "replay_buffer": target.name}, file)
        return target, True
    return target, False
