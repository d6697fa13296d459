from pathlib import Path

import pytest


@pytest.fixture
def write_glb(tmp_path):
    def write(data: bytes, name="test.glb") -> Path:
        path = tmp_path / name
        path.write_bytes(data)
        return path

    return write
