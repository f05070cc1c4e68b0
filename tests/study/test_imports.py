"""Importing the study package and the commands stays light (no pybullet, torch, ray…)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("pybullet", "torch", "matplotlib", "pinocchio", "ray")


def loaded_after(code: str) -> list[str]:
    probe = f"{code}; import sys; print(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    return eval(out.stdout.strip().splitlines()[-1])


def test_study_imports_no_heavy_modules():
    assert loaded_after("import hrcdsl.study, hrcdsl.study.sweep, hrcdsl.study.engines, "
                        "hrcdsl.commands.study, hrcdsl.commands.sweep") == []


def test_check_and_graph_never_import_ray():
    assert "ray" not in loaded_after(
        "from hrcdsl.cli import main; main(['check', 'examples/tapping.hrc']); "
        "main(['graph', 'examples/tapping.hrc', '--format', 'dot'])")
