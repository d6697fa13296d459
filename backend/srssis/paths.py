"""The repository's folders, named once: everything else asks here instead of counting parents."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHARED_DIR = ROOT / "shared"  # constants, schemas and the protocol both halves read
WEB_DIR = ROOT / "web"
NODE_MODULES = ROOT / "node_modules"


def cache_root() -> Path:
    """Generated scenes, references and compiled kernels: `$SRSSIS_CACHE`, else `.cache/`."""
    return Path(os.environ.get("SRSSIS_CACHE", ROOT / ".cache"))


def cache_dir(name: str) -> Path:
    """One kind of cached thing's folder under the cache root, made on first use."""
    path = cache_root() / name
    path.mkdir(parents=True, exist_ok=True)
    return path
