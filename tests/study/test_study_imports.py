"""Importing the study package and the command stays light (no pybullet, torch, matplotlib)."""

import subprocess
import sys


def test_study_imports_no_heavy_modules():
    code = ("import sys, hrcdsl.study, hrcdsl.commands.study; "
            "print(sorted(m for m in ('pybullet', 'torch', 'matplotlib', 'pinocchio') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
