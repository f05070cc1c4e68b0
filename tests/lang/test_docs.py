"""The examples in docs/language.md run as written."""

import re
from pathlib import Path

import pytest

from hrcdsl.cli import main
from hrcdsl.lang import check_source
from hrcdsl.lang.codes import CODES

ROOT = Path(__file__).resolve().parents[2]
DOC = (ROOT / "docs" / "language.md").read_text()
HRC = re.findall(r"```hrc\n(.*?)```", DOC, re.S)
PY = re.findall(r"```python\n(.*?)```", DOC, re.S)


@pytest.mark.parametrize("src", HRC)
def test_hrc_blocks_check_clean(src):
    r = check_source(src, "doc.hrc")
    assert r.ok and not r.diagnostics, r.diagnostics


def test_tutorial_error_output_is_what_check_prints(tmp_path, monkeypatch, capsys):
    bad = HRC[0].replace("[(approach(ID)", "[(aproach(ID)")
    (tmp_path / "two_holes.hrc").write_text(bad)
    monkeypatch.chdir(tmp_path)
    assert main(["check", "two_holes.hrc"]) == 1
    shown = re.search(r"```text\n(two_holes\.hrc:10.*?)```", DOC, re.S).group(1)
    assert capsys.readouterr().out == shown


def test_python_example_runs(monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    exec(compile(PY[0], "docs/language.md", "exec"), {})
    out = capsys.readouterr().out
    assert "('executeTapping(3)', 'tool == tap and reached(hole(3))', True)" in out


def test_every_code_is_documented():
    for code in CODES:
        assert f"**{code}**" in DOC, code


def test_package_docstring_example():
    import doctest

    import hrcdsl.lang

    result = doctest.testmod(hrcdsl.lang)
    assert result.attempted >= 2 and result.failed == 0
