"""The code's shape, held by tests: modules stay small, no module reaches into another's private
names, and the repository's folders are named in one place (srssis.paths)."""

import ast
import re
from pathlib import Path

import pytest

from srssis.paths import ROOT

PACKAGE = ROOT / "backend" / "srssis"
MAX_LINES = 400
SOURCES = sorted(PACKAGE.rglob("*.py"))
WEB_SOURCES = sorted(p for p in (ROOT / "web").rglob("*.js"))


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _private_uses(path: Path) -> list[str]:
    """`from srssis.x import _y`, and `x._y` where x is a srssis module imported here."""
    tree = ast.parse(path.read_text())
    found, modules = [], {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("srssis"):
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    found.append(f"from {node.module} import {alias.name}")
                modules[alias.asname or alias.name] = f"{node.module}.{alias.name}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("srssis"):
                    modules[alias.asname or alias.name.split(".")[0]] = alias.name
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in modules
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            found.append(f"{node.value.id}.{node.attr}")
    return found


@pytest.mark.parametrize("path", SOURCES + WEB_SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_is_over_400_lines(path):
    assert len(path.read_text().splitlines()) <= MAX_LINES


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_private_name_of_another_module_is_used(path):
    assert _private_uses(path) == []


def test_the_repository_root_is_computed_only_in_paths():
    offenders = [str(p.relative_to(ROOT)) for p in [*SOURCES, *(ROOT / "tests").rglob("*.py"), *(ROOT / "e2e").rglob("*.py")]
                 if re.search(r"parents\[\d+\]", p.read_text()) and p != PACKAGE / "paths.py" and p != Path(__file__)]
    assert offenders == []


def test_the_checker_sees_a_private_use(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("from srssis.stream import encoder\nfrom srssis.render.sampler import _check\nx = encoder._MATRIX\n")
    assert _private_uses(probe) == ["from srssis.render.sampler import _check", "encoder._MATRIX"]
