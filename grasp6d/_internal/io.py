"""Files written so that a reader sees the old version or the new one, never half of either."""

from __future__ import annotations

import json
import os
from pathlib import Path


def fsync_dir(path: Path) -> None:
    """Puts a folder's entries (a rename into it) on disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, data: str | bytes) -> None:
    """Writes a file (text or bytes) so that it is either the old or the new one, never half, and
    the rename is on disk before returning (manifests, checkpoints, metrics, model configs)."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fsync_dir(path.parent)


def write_json(path: Path, obj, indent: int | None = 1) -> None:
    """Writes a result as JSON, atomically, making its folder first (a command's `--json` output:
    a missing folder must not lose a long run's result at its end)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(obj, indent=indent, default=float))


def relative_to(path: Path, folder: Path) -> str:
    """`path` relative to `folder` (POSIX separators), or its bare name where there is no relative path
    (another drive)."""
    try:
        return Path(os.path.relpath(Path(path).resolve(), Path(folder).resolve())).as_posix()
    except ValueError:
        return Path(path).name
