"""The README's task file is a real, clean program that the robot accomplishes."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _readme_program(tmp_path: Path) -> Path:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```prolog\n(.*?)```", text, re.S)
    assert block, "README lost its task-file example"
    path = tmp_path / "readme.hrc"
    path.write_text(block.group(1), encoding="utf-8")
    return path


def test_readme_example_checks_clean(tmp_path):
    path = _readme_program(tmp_path)
    out = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", "check", str(path)],
        capture_output=True, text=True, check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0 errors" in out.stdout


@pytest.mark.slow
def test_readme_example_runs_to_accomplishment(tmp_path):
    path = _readme_program(tmp_path)
    out = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", "run", str(path), "--quiet", "--duration", "60"],
        capture_output=True, text=True, check=False, timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "accomplished" in out.stdout
