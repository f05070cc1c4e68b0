"""Command-line hygiene (issue 12): clean usage errors, early output checks, quiet pipes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hrcdsl.cli import main

ROOT = Path(__file__).resolve().parents[1]
TAPPING = str(ROOT / "examples" / "tapping.hrc")
ERRORS = sorted(str(p) for p in (ROOT / "examples" / "errors").glob("*.hrc"))


@pytest.mark.parametrize(
    "argv",
    [
        ["run", TAPPING, "--seed", "-1"],
        ["dataset", "generate", "--out", "/tmp/never-written", "--seed", "-1"],
        ["dataset", "info", "/tmp/never-read", "--seed", "-1"],
        ["train", "--data", "/tmp/never-read", "--seed", "-1"],
        ["run", TAPPING, "--seed", "x"],
    ],
)
def test_negative_seed_is_a_usage_error(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "--seed: must be an integer >= 0" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["dataset", "generate", "--out", "/proc/nope"], "--out /proc/nope: cannot write there"),
        (["dataset", "generate", "--out", TAPPING], "exists and is not a directory"),
        (["train", "--data", "/tmp/never-read", "--out", "/proc/nope/m.pt"],
         "--out /proc/nope/m.pt: cannot write into /proc/nope"),
        (["train", "--data", "/tmp/never-read", "--out", str(ROOT / "examples")],
         "exists and is not a regular file"),
        (["train", "--data", "/tmp/never-read", "--figures", "/proc/nope"], "--figures"),
        (["train", "--data", "/tmp/never-read", "--grid", "--grid-out", "/proc/x/g.md"],
         "--grid-out"),
    ],
)
def test_output_paths_are_checked_before_work(argv, message, capsys):
    # fails at once: no dataset is read, no simulation starts
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def _closed_pipe(argv: list[str]) -> subprocess.CompletedProcess[bytes]:
    """Run the CLI with stdout a pipe whose reader has already gone (like ``| head -0``)."""
    r, w = os.pipe()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "hrcdsl.cli", *argv], stdout=w, stderr=subprocess.PIPE, env=env
    )
    os.close(r)
    os.close(w)
    _, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(argv, proc.returncode, b"", err)


@pytest.mark.parametrize(
    "argv",
    [
        ["check", *ERRORS],
        ["check", "--format", "json", *ERRORS],
        ["graph", TAPPING],
        ["--help"],
    ],
    ids=["check", "check-json", "graph", "help"],
)
def test_closed_stdout_is_quiet(argv):
    proc = _closed_pipe(argv)
    assert b"BrokenPipeError" not in proc.stderr and b"Traceback" not in proc.stderr, proc.stderr
    assert b"Exception ignored" not in proc.stderr


def test_check_piped_into_head_prints_one_line():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = f"{sys.executable} -m hrcdsl.cli check {' '.join(ERRORS)} | head -1"
    for _ in range(5):
        proc = subprocess.run(cmd, shell=True, capture_output=True, env=env, timeout=120)
        assert proc.stdout.count(b"\n") == 1
        assert b"Traceback" not in proc.stderr and b"BrokenPipe" not in proc.stderr


def test_no_command_prints_help_to_stderr_with_rc_2(capsys):
    assert main([]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert "usage: hrcdsl" in err and "check" in err


def test_dataset_generate_help_has_a_description(capsys):
    with pytest.raises(SystemExit):
        main(["dataset", "generate", "--help"])
    out = capsys.readouterr().out
    assert "Record labelled interaction sequences" in out
    assert "example: hrcdsl dataset generate" in out


def test_no_pybullet_banner_and_singular_wording(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", "run", TAPPING, "--duration", "0.2",
         "--intention", "none"],
        capture_output=True, text=True, env=env, timeout=120,
    )
    assert run.returncode == 1, run.stderr  # not accomplished in 0.2 s
    assert "pybullet build time" not in run.stderr + run.stdout
    gen = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", "dataset", "generate", "--out",
         str(tmp_path / "d"), "--sequences", "1"],
        capture_output=True, text=True, env=env, timeout=120,
    )
    assert gen.returncode == 0, gen.stderr
    assert "pybullet build time" not in gen.stderr + gen.stdout
    assert "wrote 1 sequence (" in gen.stdout and "1 window of" in gen.stdout
    assert "recording" not in gen.stderr  # no progress bar into a pipe


def test_require_extra_names_the_extra():
    from hrcdsl.commands.common import MissingExtraError, require_extra
    from hrcdsl.errors import UsageError

    require_extra("check", "sim", "json")  # present: nothing happens
    with pytest.raises(MissingExtraError, match=r"needs no_such_mod_x, which is not installed; "
                       r"install it with: pip install 'hrcdsl\[sim\]'"):
        require_extra("run", "sim", "json", "no_such_mod_x")
    assert issubclass(MissingExtraError, UsageError)
