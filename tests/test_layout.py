"""The layout as docs/design.md states it: import contracts kept, no private imports across
packages, every module listed."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "tpi_logs"


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _package_of(module: str) -> str:
    """``tpi_logs.ingest.run`` → ``tpi_logs.ingest``; top-level modules are their own package."""
    parts = module.split(".")
    return ".".join(parts[:2])


def test_the_import_contracts_are_kept() -> None:
    """pyproject's [tool.importlinter] contracts: the data-flow layers, the pure core, no cycles."""
    pytest.importorskip("importlinter")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    lint = Path(sys.executable).with_name("lint-imports")
    command = [str(lint)] if lint.exists() else [sys.executable, "-m", "importlinter.cli"]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, env=env, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "0 broken" in result.stdout


def _statements(body: list[ast.AST]) -> Iterator[ast.AST]:
    """Every statement of ``body`` and of the bodies nested in it (functions, classes, ``if``,
    ``try`` and its handlers, loops, ``with``, ``match`` cases), where an import may stand; the
    expressions, most of a module's nodes, are not walked."""
    for node in body:
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            yield from _statements(getattr(node, field, ()))


def test_no_module_imports_a_private_name_of_another_package() -> None:
    found = []
    for path in _modules():
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for node in _statements(ast.parse(path.read_text(encoding="utf-8")).body):
            if not isinstance(node, ast.ImportFrom) or not (node.module or "").startswith(
                "tpi_logs"
            ):
                continue
            other = node.module or ""
            private_module = any(
                p.startswith("_") and not p.startswith("__") for p in other.split(".")
            )
            names = [
                a.name for a in node.names if a.name.startswith("_") and not a.name.startswith("__")
            ]
            if _package_of(other) != _package_of(module) and (private_module or names):
                found.append(f"{path.relative_to(ROOT)}: from {other} import {names}")
    assert not found, found


def test_docs_design_lists_every_module() -> None:
    design = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    missing = [
        str(p.relative_to(PACKAGE))
        for p in _modules()
        if f"`{p.relative_to(PACKAGE).as_posix()}`" not in design
    ]
    assert not missing, f"add these modules to docs/design.md: {missing}"
