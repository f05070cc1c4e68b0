"""`hrcdsl study` bad input (exit 2, one line, nothing written) and its help."""

from pathlib import Path

import pytest

from hrcdsl.cli import main

ROOT = Path(__file__).resolve().parents[2]
TAPPING = str(ROOT / "examples" / "tapping.hrc")


@pytest.mark.parametrize("extra, match", [
    (["--people", "0"], "--people must be"),
    (["--balance", "1.5"], "--balance"),
    (["--balance", "nan"], "--balance"),
    (["--modes", "passive,flying"], "unknown mode 'flying'"),
    (["--modes", "guided,guided"], "lists guided twice"),
    (["--modes", ","], "--modes is empty"),
    (["--workers", "0"], "--workers"),
    (["--duration", "-1"], "--duration"),
    (["--seed", "-3"], "--seed"),
    (["--operator", "9"], "out of range"),
    (["--operator", "1,1,2,3,4"], "lists hole(1) 2 times, but the task finishes it once"),
])
def test_bad_options_exit_2_with_one_line_and_write_nothing(tmp_path, capsys, extra, match):
    out = tmp_path / "out"
    assert main(["study", TAPPING, "--quiet", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hrcdsl study: error:") and match in err
    assert len(err.splitlines()) == 1
    assert not out.exists()


def test_missing_file(tmp_path, capsys):
    assert main(["study", str(tmp_path / "nope.hrc"), "--quiet", "--out",
                 str(tmp_path / "o")]) == 2
    assert "nope.hrc" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_task_file_with_errors_prints_its_diagnostics(tmp_path, capsys):
    bad = tmp_path / "bad.hrc"
    bad.write_text("schema(s, [(b, true)], done).\nbehavior b reach nowhere on arm\n",
                   encoding="utf-8")
    assert main(["study", str(bad), "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:2:" in err and ": error: " in err
    assert not (tmp_path / "o").exists()


def test_out_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "file.txt"
    f.write_text("x", encoding="utf-8")
    assert main(["study", TAPPING, "--quiet", "--out", str(f)]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_every_run_failing_on_bad_input_is_bad_input(tmp_path, capsys):
    # the robot is resolved inside each run (in the workers): all runs fail -> exit 2
    rc = main(["study", TAPPING, "--quiet", "--people", "1", "--modes", "passive",
               "--workers", "1", "--robot", "no_such_robot", "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hrcdsl study: error:") and "no_such_robot" in err
    assert len(err.splitlines()) == 1


def test_help_has_an_example(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["study", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "hrcdsl study examples/tapping.hrc --people 6" in out
    assert "--workers" in out and "runs.csv" in out
