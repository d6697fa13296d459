"""Files that others read while they are written (the scene and reference caches): each is written
whole under a temporary name beside it, synced, and renamed into place, so a reader never sees
half a file and a crash leaves at most a stray `.NAME.*.tmp`."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import BinaryIO, Callable


def atomic_write(path: Path, data: bytes | Callable[[BinaryIO], None]) -> None:
    """Writes `data` (bytes, or a function writing to the open binary file) to `path` atomically;
    the file is readable by all (0644), as the caches are shared."""
    path = Path(path)
    with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp", delete=False) as tmp:
        try:
            if isinstance(data, (bytes, bytearray)):
                tmp.write(data)
            else:
                data(tmp)
            tmp.flush()
            os.fsync(tmp.fileno())
        except BaseException:
            tmp.close()
            os.unlink(tmp.name)
            raise
    os.chmod(tmp.name, 0o644)
    os.replace(tmp.name, path)
