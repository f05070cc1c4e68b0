"""CLI fuzz (issue 12): random argv for each subcommand and random bytes as files.

Every call must end with an exit code (0, 1 or 2) or argparse's usage exit,
never an uncaught exception. Only fast paths run: the task file given to
``run`` and ``study`` is random bytes (a program with errors: exit 2 before
any simulation), ``dataset generate`` always gets an ``--out`` that is a
regular file (refused before recording starts), ``train`` a random dataset
directory (refused before training), and ``lsp`` (a stdio server) is left
to tests/lsp/test_fuzz.py. ``HRCDSL_FUZZ_EXAMPLES`` raises the budget.
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from hrcdsl.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = int(os.environ.get("HRCDSL_FUZZ_EXAMPLES", "25"))
SAMPLES = [p.read_bytes() for p in sorted((ROOT / "examples").rglob("*.hrc"))]

TOKENS = ["--seed", "--mode", "--balance", "--robot", "--duration", "--intention", "--quiet",
          "--format", "--at", "-o", "--people", "--workers", "--modes", "--operator", "--out",
          "--window", "--epochs", "--hidden", "--steps", "--lam", "--delta", "--batch", "--lr",
          "--kind", "--grid", "--report", "--heldout", "--model", "--help", "-h", "--version",
          "-1", "0", "1", "1e308", "nan", "inf", "-inf", "99999999999999999999", "", "x",
          "passive", "guided", "proactive", "lstm", "ff", "none", "geometric", "dot", "json",
          "text", "iiwa", "panda", "hole(1),hole(2)", "1,2,3", "/dev/zero", "/proc/nope",
          "/proc/nope/x", "balanced", "é😋", "\x00"]


def mutate(data: bytes, edits: list[tuple[int, bytes]]) -> bytes:
    for pos, chunk in edits:
        i = pos % (len(data) + 1)
        data = data[:i] + chunk + data[i + len(chunk):]
    return data


file_bytes = st.one_of(
    st.binary(max_size=400),
    st.tuples(st.sampled_from(SAMPLES),
              st.lists(st.tuples(st.integers(0, 10**6), st.binary(min_size=1, max_size=6)),
                       max_size=4)).map(lambda t: mutate(*t)),
)
argv_tail = st.lists(st.one_of(st.sampled_from(TOKENS), st.text(max_size=8)), max_size=8)


def _call(argv: list[str]) -> int:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse: --help / --version (0) or a usage error (2)
            rc = exc.code if isinstance(exc.code, int) else 2
    assert "Traceback" not in err.getvalue()
    assert rc in (0, 1, 2), (argv, rc, err.getvalue()[-2000:])
    return rc


FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    derandomize="HRCDSL_FUZZ_EXAMPLES" not in os.environ,
    phases=(Phase.explicit, Phase.generate) if "HRCDSL_FUZZ_EXAMPLES" not in os.environ
    else tuple(Phase),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("cli-fuzz")


_n = iter(range(10**9))


def _file(work: Path, data: bytes, suffix: str = ".hrc") -> str:
    p = work / f"f{next(_n)}{suffix}"
    p.write_bytes(data)
    return str(p)


@FUZZ
@given(data=st.lists(file_bytes, min_size=1, max_size=3), tail=argv_tail)
def test_check(work, data, tail):
    files = [_file(work, d) for d in data]
    _call(["check", *files, *[t for t in tail if t not in ("--help", "-h")]])
    _call(["check", "--format", "json", *files])


@FUZZ
@given(data=file_bytes, trace=st.binary(max_size=300), tick=st.text(max_size=6), tail=argv_tail)
def test_graph(work, data, trace, tick, tail):
    f = _file(work, data)
    t = _file(work, trace, ".jsonl")
    _call(["graph", f, "--at", f"{t}:{tick}", *tail])
    _call(["graph", f, "--format", "dot", "-o", str(work / "g.dot")])


@FUZZ
@given(data=file_bytes, tail=argv_tail)
def test_run_with_a_broken_program(work, data, tail):
    f = _file(work, data)
    from hrcdsl.lang import check_source

    if not any(d.severity.value == "error" for d in check_source(data.decode("utf-8", "replace"))
               .diagnostics):
        return  # a valid program would start a simulation: not in a fuzz
    _call(["run", f, "--duration", "0.1", *tail])
    _call(["study", f, "--people", "1", "--duration", "0.1", *tail])


@FUZZ
@given(samples=st.binary(max_size=600), meta=st.binary(max_size=100),
       paths=st.binary(max_size=200), tail=argv_tail)
def test_dataset_info_and_train(work, samples, meta, paths, tail):
    d = work / f"ds{next(_n)}"
    d.mkdir()
    header = b"sequence,operator,time,fx,fy,fz,x,y,z,rx,ry,rz,label\n"
    (d / "samples.csv").write_bytes(header + samples if samples[:1] != b"!" else samples)
    (d / "meta.json").write_bytes(meta)
    (d / "paths.csv").write_bytes(b"sequence,index,x,y,z\n" + paths)
    _call(["dataset", "info", str(d), *tail])
    _call(["train", "--data", str(d), "--epochs", "1", *tail])


@FUZZ
@given(tail=argv_tail)
def test_dataset_generate_never_starts(work, tail):
    not_a_dir = _file(work, b"x", ".txt")
    tail = [t for t in tail if t not in ("--help", "-h", "--version")]
    argv = ["dataset", "generate", *tail, "--out", not_a_dir]
    assert _call(argv) == 2


def test_top_level(work):
    for argv in ([], ["--version"], ["--help"], ["nosuch"], ["dataset"], ["check"]):
        _call(argv)
