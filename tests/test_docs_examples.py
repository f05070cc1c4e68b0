"""The Python examples in docs/intention.md, docs/run.md and docs/study.md run as written.

(docs/language.md, docs/executive.md and docs/control.md have their own tests;
docs/architecture.md shows signatures, not a program.)
"""

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def blocks(name: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", (ROOT / "docs" / name).read_text(), re.S)


def run_block(name: str, index: int, capsys) -> str:
    cwd = os.getcwd()
    os.chdir(ROOT)  # the examples use paths relative to the repository
    try:
        exec(compile(blocks(name)[index], f"docs/{name}", "exec"), {"__name__": "__doc__"})
    finally:
        os.chdir(cwd)
    return capsys.readouterr().out


def test_intention_features_example_prints_what_its_comments_say(capsys):
    out = run_block("intention.md", 0, capsys).splitlines()
    assert out[0].split() == ["[[", "0.", "0.02", "10.", "]]"]
    assert out[1].split() == ["[[0.", "0.2", "0.33333333]]"]


def test_intention_online_example_prints_what_its_comments_say(capsys):
    out = run_block("intention.md", 1, capsys).splitlines()
    assert out[0] == "{'hole(1)': 1.0, 'hole(2)': 0.0}"  # pushing towards hole(1)
    assert out[1] == "{'hole(1)': 1.0, 'hole(2)': 0.0} False"  # held after the release


@pytest.mark.slow
def test_run_example_runs(capsys):
    out = run_block("run.md", 0, capsys)
    assert out.startswith("lstm\nTrue ")
    assert "task accomplished" in out and "(in the operator's order)" in out


@pytest.mark.slow
def test_study_example_runs(capsys):
    out = run_block("study.md", 0, capsys)
    assert "| Passive |" in out and "| Proactive |" in out
    assert "[(0, 'passive', " in out
