"""Atomic file writes, shared by every writer of the package (models, buffers, plots, GIFs, yml).

A file is written to a temporary name beside its target and renamed over it in one step, so an
interrupted write never leaves a truncated file where a good one stood. ``tempfile.mkstemp``
creates its files readable by their owner only (0600); the finished file gets the permissions a
plain ``open()`` would give it (0666 less the umask: 0644 usually), so others on a shared server
can read what the package writes.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO


def current_umask() -> int:
    """The process umask (read by setting it and putting it back, as the os module offers no getter)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def with_suffix(path: str | os.PathLike[str], default_suffix: str | None) -> Path:
    """``path`` with ``.default_suffix`` appended if it has no suffix (as SB3 does for ``.zip``)."""
    final = Path(path)
    if default_suffix and final.suffix == "":
        final = final.with_name(f"{final.name}.{default_suffix}")
    return final


@contextmanager
def atomic_path(path: str | os.PathLike[str], default_suffix: str | None = None) -> Iterator[Path]:
    """A temporary path to write to; when the block succeeds it replaces ``path`` in one rename.

    On an error the temporary file is removed and whatever stood at ``path`` is left as it was.
    Missing parent folders are created. The temporary file keeps the target's suffix, so writers
    that pick a format from the name (matplotlib, imageio) still do.
    """
    final = with_suffix(path, default_suffix)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=final.parent, prefix=f".{final.name}.", suffix=f".tmp{final.suffix}")
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, final)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


@contextmanager
def atomic_file(path: str | os.PathLike[str], default_suffix: str | None = None, mode: str = "wb") -> Iterator[IO]:
    """An open file (``mode`` "wb" or "w") whose content replaces ``path`` in one rename when the block succeeds."""
    if mode not in ("wb", "w"):
        raise ValueError(f"mode={mode!r} is invalid: atomic files are written with 'wb' or 'w'")
    with atomic_path(path, default_suffix) as tmp, open(tmp, mode) as file:
        yield file
