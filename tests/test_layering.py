"""Imports point one way (docs/architecture.md): checked statically over every module."""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "hrcdsl"

HEAVY = {"pybullet", "pybullet_data", "torch", "pinocchio", "pygls", "lsprotocol", "ray", "rerun"}
# package -> hrcdsl subpackages/modules (and heavy libraries) it must never import
FORBIDDEN: dict[str, set[str]] = {
    "lang": {"executive", "control", "sim", "intention", "lsp", "runner", "study", "api",
             "commands", "cli"} | HEAVY,
    "executive": {"lang", "control", "sim", "intention", "lsp", "runner", "study", "api",
                  "commands", "cli"} | HEAVY,
    "control": {"lang", "executive", "sim", "intention", "lsp", "runner", "study", "api",
                "commands", "cli", "torch", "pygls", "lsprotocol"},
    "sim": {"lang", "executive", "intention", "lsp", "runner", "study", "api", "commands",
            "cli", "torch", "pygls", "lsprotocol"},
    "intention": {"lang", "lsp", "runner", "study", "api", "commands", "cli", "pygls",
                  "lsprotocol"},
    "lsp": {"executive", "control", "sim", "intention", "runner", "study", "api", "cli",
            "pybullet", "torch", "pinocchio", "rerun", "view"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def _violations(package: str) -> list[str]:
    bad = []
    for path in sorted((PKG / package).rglob("*.py")):
        for name in _imports(path):
            parts = name.split(".")
            target = parts[1] if parts[0] == "hrcdsl" and len(parts) > 1 else parts[0]
            if target in FORBIDDEN[package]:
                bad.append(f"{path.relative_to(PKG.parent)} imports {name}")
    return bad


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_imports_point_one_way(package):
    assert _violations(package) == []


def test_nothing_imports_the_cli():
    offenders = [
        str(p.relative_to(PKG.parent))
        for p in PKG.rglob("*.py")
        if p.name != "cli.py" and any(n == "hrcdsl.cli" for n in _imports(p))
    ]
    assert offenders == []


def test_the_robot_model_is_stdlib_only_and_the_only_workspace():
    # hrcdsl/robotmodel.py is shared by lang/ (E504) and control/ + the runner: it may
    # import nothing but the standard library, and no other module defines a Workspace.
    import sys

    # (hrcdsl.files, the bounded reader of robot files, is stdlib-only itself; see below)
    for name in ("robotmodel.py", "files.py", "errors.py"):
        outside = {n for n in _imports(PKG / name)
                   if n.split(".")[0] not in sys.stdlib_module_names
                   and n not in ("__future__", "hrcdsl.files", "hrcdsl.errors")}
        assert outside == set(), name
    owners = [
        str(p.relative_to(PKG.parent)) for p in PKG.rglob("*.py")
        if any(isinstance(n, ast.ClassDef) and n.name == "Workspace"
               for n in ast.walk(ast.parse(p.read_text(encoding="utf-8"))))
    ]
    assert owners == ["hrcdsl/robotmodel.py"]
