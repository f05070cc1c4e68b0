"""The executive's docs run, and its imports point one way (never hrcdsl.lang)."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_executive_md_example_runs(capsys):
    text = (ROOT / "docs" / "executive.md").read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    exec(compile(block, "docs/executive.md", "exec"), {})
    out = capsys.readouterr().out
    assert "tapping/tappingTask(1)/approach(1)" in out and "lost arm to" in out


def test_executive_never_imports_the_language_front_end():
    for path in (ROOT / "hrcdsl" / "executive").glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                assert not name.startswith("hrcdsl.lang"), f"{path.name} imports {name}"
                assert name.split(".")[0] not in {"torch", "pybullet", "pygls", "pinocchio"}


def test_package_doctest():
    import doctest

    import hrcdsl.executive
    import hrcdsl.executive.intention

    for mod in (hrcdsl.executive, hrcdsl.executive.intention):
        res = doctest.testmod(mod)
        assert res.failed == 0 and res.attempted > 0
