"""Nothing lost: Ctrl-C / SIGTERM stop a study at once, SIGKILL + --resume, no orphans.

Each test runs `hrcdsl study` in its own session (start_new_session) and
reads the process table (/proc) for processes of that session afterwards: a
worker left behind would still be in it.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hrcdsl.study import read_csv

ROOT = Path(__file__).resolve().parents[2]
TAPPING = str(ROOT / "examples" / "tapping.hrc")
STUDY = ["study", TAPPING, "--people", "3", "--modes", "passive,proactive", "--duration", "2",
         "--workers", "2", "--quiet"]
CLI = [sys.executable, "-c",
       "import sys; from hrcdsl.cli import main; sys.exit(main(sys.argv[1:]))"]

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc"),
]


def session_members(sid: int) -> list[int]:
    """Pids of live (not zombie) processes whose session id is ``sid``."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if fields[0] != "Z" and int(fields[3]) == sid:  # state, ppid, pgrp, session
            out.append(int(entry.name))
    return out


def no_process_left(sid: int, within: float = 3.0) -> list[int]:
    deadline = time.monotonic() + within
    while (left := session_members(sid)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return left


def start(out: Path, *extra: str) -> subprocess.Popen:
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    return subprocess.Popen([*CLI, *STUDY, "--out", str(out), *extra], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def wait_for_rows(proc: subprocess.Popen, csv: Path, rows: int, timeout: float = 240) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if csv.is_file():
            n = csv.read_text(encoding="utf-8").count("\n") - 1
            if n >= rows:
                return n
        time.sleep(0.1)
    raise AssertionError("no run finished in time")


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_study_at_once_keeping_the_finished_runs(tmp_path, sig, code):
    out = tmp_path / "res"
    proc = start(out)
    wait_for_rows(proc, out / "runs.csv", 1)
    t0 = time.monotonic()
    os.killpg(proc.pid, sig)  # as Ctrl-C does: the whole process group gets it
    stdout, stderr = proc.communicate(timeout=30)
    took = time.monotonic() - t0
    assert proc.returncode == code, stderr
    assert took < 5.0, took
    assert "Traceback" not in stderr and "Traceback" not in stdout
    assert f"interrupted ({sig.name})" in stderr and f"--resume {out}" in stderr
    kept = read_csv(out / "runs.csv")
    assert 1 <= len(kept) < 6
    assert f"{len(kept)} of 6 runs" in stdout and "| Passive |" in stdout  # the table so far
    assert no_process_left(proc.pid) == []


def test_killed_and_resumed_gives_the_same_files_as_uninterrupted(tmp_path):
    whole = tmp_path / "whole"
    ref = start(whole)
    _, err = ref.communicate(timeout=600)
    assert ref.returncode == 0, err

    part = tmp_path / "part"
    proc = start(part)
    n = wait_for_rows(proc, part / "runs.csv", 1)
    proc.kill()  # SIGKILL: no clean-up in the study process at all
    proc.communicate()
    assert n < 6
    assert no_process_left(proc.pid) == []  # the workers died with it
    assert 1 <= len(read_csv(part / "runs.csv")) < 6

    env = os.environ | {"PYTHONPATH": str(ROOT)}
    resumed = subprocess.run([*CLI, *STUDY, "--resume", str(part)], cwd=ROOT, env=env,
                             capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert "resumed from runs.csv" in resumed.stdout
    for name in ("runs.csv", "table.md"):
        assert (part / name).read_bytes() == (whole / name).read_bytes(), name


def test_resume_refuses_other_settings(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "study.json").write_text('{"people": 9}', encoding="utf-8")
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    res = subprocess.run([*CLI, *STUDY, "--resume", str(out)], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "people = 9" in res.stderr and "the options that started it" in res.stderr
    assert "Traceback" not in res.stderr


def test_a_script_without_a_main_guard_is_told_what_to_add(tmp_path):
    script = tmp_path / "unguarded.py"
    script.write_text(
        "from hrcdsl.study import StudyConfig, run_study\n"
        f"run_study({TAPPING!r}, StudyConfig(people=1, modes=('passive',), duration=1.0,\n"
        "                                   trace_person=None))\n", encoding="utf-8")
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    res = subprocess.run([sys.executable, str(script)], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode != 0
    assert f"{script}:2:" in res.stderr
    assert 'if __name__ == "__main__":' in res.stderr
    assert "freeze_support" not in res.stderr and "worker process died" not in res.stderr
