"""Golden tests: each examples/errors/NAME.hrc gives exactly NAME.expected.

Regenerate after an intended message change with
    HRCDSL_UPDATE_GOLDENS=1 .venv/bin/python -m pytest tests/lang/test_goldens.py
and review the diff. Update mode only writes: every golden test it touches then
fails with "golden written", so a run with the variable set can never pass.
"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hrcdsl.cli import main
from hrcdsl.lang.codes import CODES

ROOT = Path(__file__).resolve().parents[2]
ERRORS = sorted((ROOT / "examples" / "errors").glob("*.hrc"))
EXAMPLES = sorted((ROOT / "examples").glob("*.hrc"))
UPDATE = os.environ.get("HRCDSL_UPDATE_GOLDENS") == "1"
# codes without a golden file, and why
NO_GOLDEN = {
    "E103": "needs a 20 MB file; tested in test_parser.py",
    "W605": "needs a robot config without [workspace]; none is shipped",
}


def _golden(expected_file: Path, out: str) -> str:
    """The expected text; in update mode write ``out`` there and fail (never pass)."""
    if UPDATE:
        expected_file.write_text(out, encoding="utf-8")
        pytest.fail(
            f"golden written: {expected_file.name} (HRCDSL_UPDATE_GOLDENS=1 only writes); "
            "review the diff and rerun without it",
            pytrace=False,
        )
    return expected_file.read_text(encoding="utf-8")


def test_update_mode_writes_and_never_passes(tmp_path, monkeypatch):
    f = tmp_path / "X.expected"
    f.write_text("old\n", encoding="utf-8")
    monkeypatch.setattr(sys.modules[__name__], "UPDATE", False)
    assert _golden(f, "new\n") == "old\n"  # normal mode reads, writes nothing
    monkeypatch.setattr(sys.modules[__name__], "UPDATE", True)
    with pytest.raises(pytest.fail.Exception, match="golden written"):
        _golden(f, "new\n")
    assert f.read_text(encoding="utf-8") == "new\n"


@pytest.fixture(autouse=True)
def _in_repo_root(monkeypatch):
    monkeypatch.chdir(ROOT)


@pytest.mark.parametrize("path", ERRORS, ids=lambda p: p.stem)
def test_error_example_matches_golden(path, capsys):
    rel = path.relative_to(ROOT).as_posix()
    rc = main(["check", rel])
    out = capsys.readouterr().out
    expected_file = path.with_suffix(".expected")
    expected = _golden(expected_file, out)
    assert out == expected
    assert rc == (1 if re.search(r": error\[", expected) else 0)
    # the file demonstrates the code it is named after (NAME or NAME-variant)
    assert f"[{path.stem.split('-')[0]}]" in out


def test_every_code_has_an_example():
    have = {p.stem.split("-")[0] for p in ERRORS}
    missing = set(CODES) - have - set(NO_GOLDEN)
    assert not missing, f"codes without examples/errors/CODE.hrc: {sorted(missing)}"


def test_every_golden_has_its_example():
    for exp in (ROOT / "examples" / "errors").glob("*.expected"):
        assert exp.with_suffix(".hrc").exists(), exp


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_shipped_examples_are_clean(path, capsys):
    rc = main(["check", path.relative_to(ROOT).as_posix()])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert out.strip() == "0 errors, 0 warnings"


def test_check_all_examples_subprocess_exit_0_and_light_imports():
    code = (
        "import sys; from hrcdsl.cli import main; rc = main(sys.argv[1:]);"
        "bad = [m for m in ('pybullet', 'torch', 'pygls', 'pinocchio') if m in sys.modules];"
        "print('HEAVY:' + ','.join(bad)); sys.exit(rc)"
    )
    files = [p.relative_to(ROOT).as_posix() for p in EXAMPLES]
    out = subprocess.run(
        [sys.executable, "-c", code, "check", *files],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "HEAVY:\n" in out.stdout


def test_json_format(capsys):
    rc = main(["check", "--format", "json", "examples/errors/E201.hrc", "examples/tapping.hrc"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 1
    assert [d["code"] for d in data] == ["E201"]
    d = data[0]
    assert set(d) == {
        "file",
        "line",
        "column",
        "end_line",
        "end_column",
        "severity",
        "code",
        "message",
    }
    assert (d["file"], d["line"], d["column"], d["end_column"]) == (
        "examples/errors/E201.hrc",
        6,
        27,
        34,
    )
    assert d["severity"] == "error"


def test_missing_file_is_usage_error_exit_2(capsys):
    rc = main(["check", "examples/tapping.hrc", "no/such.hrc"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "no such file: no/such.hrc" in err


def test_warnings_only_exit_0(capsys):
    assert main(["check", "examples/errors/W601.hrc"]) == 0
    assert capsys.readouterr().out.endswith("0 errors, 8 warnings\n")


def test_non_ascii_source_on_an_ascii_terminal(tmp_path):
    f = tmp_path / "u.hrc"
    f.write_text("schema(main, [(b, café(1))], true). % λ\nbehavior b monitor\n", "utf-8")
    env = {**os.environ, "PYTHONIOENCODING": "ascii"}
    out = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", "check", str(f)],
        capture_output=True,
        cwd=ROOT,
        env=env,
        check=False,
    )
    assert out.returncode == 1, out.stderr
    assert b"Traceback" not in out.stderr
    assert b"caf\\xe9(1)" in out.stdout
