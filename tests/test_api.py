import doctest

import hrcdsl.api


def test_api_docstring_example_runs():
    failures, tried = doctest.testmod(hrcdsl.api, verbose=False)
    assert tried >= 5
    assert failures == 0


def test_api_load_reports_errors_as_program_error(tmp_path):
    from hrcdsl.errors import ProgramError

    bad = tmp_path / "bad.hrc"
    bad.write_text("schema(a, [(b, true)], true).\n", encoding="utf-8")
    try:
        hrcdsl.api.load(bad)
    except ProgramError as exc:
        assert exc.diagnostics
    else:
        raise AssertionError("load of a file with an undefined subtask must fail")
