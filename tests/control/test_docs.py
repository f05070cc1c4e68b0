"""The examples in docs/control.md run, and its robot TOML example loads."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hrcdsl.control.kinematics import Kinematics
from hrcdsl.control.robot import load_robot

DOC = Path(__file__).resolve().parents[2] / "docs" / "control.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_python_examples_run(index: int, capsys) -> None:
    code = _blocks("python")[index]
    exec(compile(code, f"{DOC}:python[{index}]", "exec"), {"__name__": "__doc_example__"})


def test_robot_toml_example_loads(tmp_path: Path) -> None:
    (block,) = _blocks("toml")
    path = tmp_path / "myarm.toml"
    path.write_text(block, encoding="utf-8")
    cfg = load_robot(str(path))
    assert cfg.name == "myarm" and cfg.nq == 6
    kin = Kinematics(cfg)
    assert cfg.workspace.contains(kin.fk(cfg.home_q))
