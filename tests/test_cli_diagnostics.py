"""Commands that load a task file report its errors exactly as `hrcdsl check` does."""

import subprocess
import sys

import pytest


@pytest.mark.parametrize("command", ["run", "study", "graph"])
def test_load_errors_read_like_check_and_exit_2(tmp_path, command):
    bad = tmp_path / "bad.hrc"
    bad.write_text("schema(a, [(b, true)], true).\n", encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", command, str(bad)],
        capture_output=True, text=True, check=False, timeout=120,
    )
    assert out.returncode == 2, out.stdout + out.stderr
    assert "Traceback" not in out.stderr
    assert "undefined task 'b'" in out.stderr
    if command != "graph":
        assert f"{bad}:1:13: error[E201]" in out.stderr
        assert "^" in out.stderr
