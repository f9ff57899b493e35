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
    try:
        fd, tmp = tempfile.mkstemp(dir=final.parent, prefix=f".{final.name}.", suffix=f".tmp{final.suffix}")
    except OSError as err:  # named for the file meant, not the random temporary name
        raise type(err)(err.errno, err.strerror, str(final)) from None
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


def check_writable(path: str | os.PathLike[str], default_suffix: str | None = None) -> Path:
    """The file a writer of :func:`atomic_path` will write for ``path``, checked before any work is done
    (an episode played, a model loaded), so that a bad output path fails at once rather than at the end.

    The nearest existing folder above the file must take a new file: a temporary one is created there
    and removed again, as only trying tells (``/proc``, read-only mounts, and for root every mode bit
    says yes). Folders still missing are left for the writer to create.

    :raises ValueError: naming the path and why it cannot be written.
    """
    final = with_suffix(path, default_suffix)
    if final.is_dir():
        raise ValueError(f"cannot write {final}: it is a folder; give a file name")
    folder = final.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise ValueError(f"cannot write {final}: {folder} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=f".{final.name}.", suffix=".tmp")
    except OSError as err:
        raise ValueError(f"cannot write {final}: {folder} takes no new file ({err.strerror})") from None
    os.close(fd)
    os.remove(probe)
    return final
