"""``robot "file.toml"``: a custom robot named in the task file (issue 12)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from hrcdsl.lang import check_file, load
from hrcdsl.lang.parser import parse
from hrcdsl.lang.printer import print_module

ROBOTS = Path(__file__).resolve().parents[2] / "robots"
TASK = """robot "{robot}"
resource arm
target t at ({x}, 0.0, 0.30) radius 0.03
schema(top, [(go, true)], false).
behavior go reach t on arm
"""


def _task(tmp_path: Path, robot: str, x: float = 0.5) -> Path:
    (tmp_path / "arms").mkdir(exist_ok=True)
    shutil.copy(ROBOTS / "iiwa.toml", tmp_path / "arms" / "my_arm.toml")
    f = tmp_path / "task.hrc"
    f.write_text(TASK.format(robot=robot, x=x), encoding="utf-8")
    return f


def test_a_robot_file_relative_to_the_task_file_checks_and_loads(tmp_path):
    f = _task(tmp_path, "arms/my_arm.toml")
    assert [d.code for d in check_file(f).diagnostics] == []
    program = load(f)
    assert program.robot == str(tmp_path / "arms" / "my_arm.toml")
    from hrcdsl.control.robot import load_robot

    assert load_robot(program.robot).ee_frame == "lbr_iiwa_link_7"


def test_the_robot_file_decides_reachability(tmp_path):
    f = _task(tmp_path, "arms/my_arm.toml", x=3.0)
    (d,) = check_file(f).diagnostics
    assert d.code == "E504" and "beyond the robot's reach" in d.message


def test_a_missing_or_wrong_robot_file_is_e207_at_the_string(tmp_path):
    f = _task(tmp_path, "arms/nope.toml")
    (d,) = check_file(f).diagnostics
    assert d.code == "E207" and "no such file" in d.message
    assert (d.span.line, d.span.column) == (1, 7)
    f = _task(tmp_path, "arms/my_arm.urdf")
    (d,) = check_file(f).diagnostics
    assert d.code == "E207" and "ending in .toml" in d.message
    (tmp_path / "arms" / "bad.toml").write_bytes(b"[workspace\n")
    f = _task(tmp_path, "arms/bad.toml")
    (d,) = check_file(f).diagnostics
    assert d.code == "E207" and "cannot read" in d.message


def test_a_fifo_as_robot_file_is_refused_without_hanging(tmp_path):
    import os

    f = _task(tmp_path, "arms/pipe.toml")
    os.mkfifo(tmp_path / "arms" / "pipe.toml")
    out = subprocess.run([sys.executable, "-m", "hrcdsl.cli", "check", str(f)], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 1 and "E207" in out.stdout and "FIFO" in out.stdout


def test_the_printer_keeps_the_quotes():
    for src in ('robot "arms/a.toml"', "robot iiwa"):
        module, diags = parse(src + "\n")
        assert diags == [] and module is not None
        assert print_module(module).startswith(src)
