"""The project's shared/ folder: constants and schemas read by both the server and the client."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

from srssis.paths import SHARED_DIR


@cache
def load(name: str) -> dict:
    return json.loads((SHARED_DIR / name).read_text())


def constants() -> dict:
    return load("constants.json")


def camera_schema() -> dict:
    return load("camera.schema.json")
