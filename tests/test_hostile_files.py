"""Every user-named file outside the language front end is read bounded (issue 12).

A FIFO (would hang), /dev/zero (would exhaust memory) and a directory give a
one-line error and exit 2 from the command that reads them.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hrcdsl.cli import main

ROOT = Path(__file__).resolve().parents[1]
TAPPING = str(ROOT / "examples" / "tapping.hrc")




def _cli(argv: list[str]) -> subprocess.CompletedProcess[str]:
    """Run the CLI in a subprocess (a hang shows as a timeout, not a stuck test run)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", *argv],
        capture_output=True, text=True, timeout=60, env=env,
    )


def test_graph_at_refuses_hostile_trace(hostile):
    path, kind = hostile
    proc = _cli(["graph", TAPPING, "--at", f"{path}:0"])
    assert proc.returncode == 2, proc.stderr
    assert kind in proc.stderr and "Traceback" not in proc.stderr


def test_robot_file_refuses_hostile_path(hostile, tmp_path):
    from hrcdsl.control.errors import RobotConfigError
    from hrcdsl.control.robot import load_robot

    path, kind = hostile
    link = tmp_path / "robot.toml"
    link.symlink_to(path)
    with pytest.raises(RobotConfigError, match=kind):
        load_robot(str(link))


def test_oversized_robot_file_is_refused(tmp_path):
    from hrcdsl.control.errors import RobotConfigError
    from hrcdsl.control.robot import load_robot

    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (1 << 20) + "\n")
    with pytest.raises(RobotConfigError, match="larger than the limit of 1 MiB"):
        load_robot(str(big))


def test_model_file_refuses_hostile_path(hostile, tmp_path):
    from hrcdsl.intention.errors import ModelFileError
    from hrcdsl.intention.models import load_model

    path, kind = hostile
    with pytest.raises(ModelFileError, match=kind):
        load_model(path)


def test_study_trace_reader_refuses_hostile_path(hostile):
    from hrcdsl.errors import HrcError
    from hrcdsl.study.plots import read_trace

    path, kind = hostile
    with pytest.raises(HrcError, match=kind):
        read_trace(path)


def test_dataset_dir_with_fifo_samples_exits_2(tmp_path, capsys):
    os.mkfifo(tmp_path / "samples.csv")
    assert main(["dataset", "info", str(tmp_path)]) == 2
    assert "FIFO" in capsys.readouterr().err
