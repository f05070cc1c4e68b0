import subprocess
import sys


def test_import_is_light():
    code = (
        "import sys, hrcdsl, hrcdsl.ltm, hrcdsl.diagnostics, hrcdsl.cli;"
        "bad = [m for m in ('pybullet', 'torch', 'pygls', 'pinocchio') if m in sys.modules];"
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_cli_without_command_shows_help_and_exits_2():
    out = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli"], capture_output=True, text=True, check=False
    )
    assert out.returncode == 2
    # a usage error: the help goes to stderr, like argparse's own errors (issue 12)
    assert "usage: hrcdsl" in out.stderr and out.stdout == ""
