"""The incremental re-check (hrcdsl.lang.incremental) gives exactly a fresh check's result.

Random edit sequences (characters and lines inserted and deleted, lines
broken and joined, names broken and fixed, postconditions and effects
flipped, edits undone) on the examples and on generated programs:
after every edit the reused result must equal ``check_source`` on the new
text from scratch, diagnostics and symbol index alike.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrcdsl.lang import check_source
from hrcdsl.lang.compiler import CompiledLibrary, _GInst
from hrcdsl.lang.incremental import CheckCache, _identical

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted(
    [*ROOT.glob("examples/*.hrc"), *ROOT.glob("examples/errors/*.hrc")], key=lambda p: p.name
)


def generated(blocks: int, *, params: bool = True) -> str:
    """A valid program of ``blocks`` independent subtasks (the shape of bench/lsp.py's file)."""
    out = ["robot iiwa", "balance 0.5", "resource arm", "var tool = tap"]
    if params:
        out += ["param lambda = 0.4", "define busy = any I in 1..3: not done0"]
    for n in range(blocks):
        out += [
            f"target t{n} at (0.5, 0.0, 0.2) radius 0.02",
            f"var done{n} = false",
            f"schema(task{n},",
            f"       [(go{n}, tool == tap and not done{n}),",
            f"        (work{n}, reached(t{n}))],",
            f"       done{n}).",
            f"behavior go{n} reach t{n} on arm",
            f"behavior work{n} tap t{n} on arm then done{n} := true",
        ]
    listed = ", ".join(f"(task{i}, true)" for i in range(blocks))
    out.append(f"schema(main, [{listed}], true).")
    return "\n".join(out) + "\n"


def _same(cache: CheckCache, text: str, file: str) -> None:
    got = cache.check(text, file)
    fresh = check_source(text, file)
    assert got.diagnostics == fresh.diagnostics
    assert (got.program is None) == (fresh.program is None)
    assert got.symbols == fresh.symbols
    assert sorted(got.plugins) == sorted(fresh.plugins)
    assert got.modules.keys() == fresh.modules.keys()
    for name, module in got.modules.items():  # the same declarations, spans and all
        assert _identical(module.items, fresh.modules[name].items)
    if got.program is not None and fresh.program is not None:
        assert _grounded(got.program.library) == _grounded(fresh.program.library)


def _grounded(lib: CompiledLibrary) -> object:
    """What the check-time expansion left in the library (clause ids aside), comparable."""

    def cond(c: object) -> object:
        return None if c is None else (c.expr, c.span)  # type: ignore[attr-defined]

    def inst(g: _GInst) -> object:
        b = g.behavior
        behavior = None if b is None else (b[0], b[1], b[2], cond(b[3]), b[4], b[5])
        subtasks = tuple((t, cond(r), w, sp) for t, r, w, sp in g.subtasks)
        return (g.term, g.span, subtasks, cond(g.post), behavior)

    return (
        {t: inst(g) for t, g in lib._ground.items()},
        list(lib._ground),
        lib._depth,
        lib.used_params,
        {k: cond(v) for k, v in lib._derived_ground.items()},
    )


_CHARS = st.sampled_from([*'ax_1 \n(),.:=%"', "x", "go", " and ", "schema", "var "])


@st.composite
def _edit(draw: st.DrawFn, text: str, history: list[str]) -> str:
    """One editor change of ``text``: what a user might type, delete, or undo."""
    kind = draw(
        st.sampled_from(["insert", "delete", "line", "dup", "rename", "rename", "swap", "swap",
                         "undo", "dot", "flip", "flip", "enter", "join", "split"])
    )
    n = len(text)
    if kind == "insert":
        at = draw(st.integers(0, n))
        return text[:at] + draw(_CHARS) + text[at:]
    if kind == "delete" and n:
        at = draw(st.integers(0, n - 1))
        return text[:at] + text[at + draw(st.integers(1, 3)) :]
    lines = text.split("\n")
    if kind == "line" and len(lines) > 1:
        i = draw(st.integers(0, len(lines) - 1))
        return "\n".join(lines[:i] + lines[i + 1 :])
    if kind == "dup" and lines:
        i = draw(st.integers(0, len(lines) - 1))
        return "\n".join(lines[: i + 1] + lines[i:])
    if kind == "rename":
        words = sorted({w for w in _words(text) if len(w) > 1})
        if words:
            w = draw(st.sampled_from(words))
            occurrences = text.count(w)
            k = draw(st.integers(0, occurrences - 1))
            at = -1
            for _ in range(k + 1):
                at = text.index(w, at + 1)
            new = w + draw(st.sampled_from(["x", "2", ""]))
            if w in ("false", "true"):
                new = draw(st.sampled_from(["0", "tap", new]))
            return text[:at] + new + text[at + len(w) :]
    if kind == "swap":  # one name for a similar one (go1 for go0): often a valid, new program
        words = sorted({w for w in _words(text) if len(w) > 1})
        if words:
            w = draw(st.sampled_from(words))
            stem = w.rstrip("0123456789")
            similar = [x for x in words if x != w and x.rstrip("0123456789") == stem]
            other = draw(st.sampled_from(similar or words))
            at = draw(st.sampled_from([m.start() for m in _WORD.finditer(text) if m[0] == w]))
            return text[:at] + other + text[at + len(w) :]
    if kind == "flip":  # a postcondition or an effect nothing / something can make true (W607)
        flips = [m for m in _FLIP.finditer(text)]
        if flips:
            m = draw(st.sampled_from(flips))
            new = _FLIPPED[m[0]] if m[0] in _FLIPPED else draw(st.sampled_from(_FLIP_TO))
            return text[: m.start()] + new + text[m.end() :]
    if kind == "enter":  # a blank line: every line below moves down
        at = draw(st.sampled_from([0, *(i + 1 for i, c in enumerate(text) if c == "\n")]))
        return text[:at] + "\n" + text[at:]
    if kind == "join" and "\n" in text:  # a line joined to the next (space kept or not)
        at = draw(st.sampled_from([i for i, c in enumerate(text) if c == "\n"]))
        return text[:at] + draw(st.sampled_from(["", " "])) + text[at + 1 :]
    if kind == "split":  # a line broken at a space (inside a declaration, often)
        spaces = [i for i, c in enumerate(text) if c == " "]
        if spaces:
            at = draw(st.sampled_from(spaces))
            return text[:at] + "\n" + text[at + 1 :]
    if kind == "undo" and history:
        return draw(st.sampled_from(history))
    if kind == "dot" and "." in text:
        at = draw(st.sampled_from([i for i, c in enumerate(text) if c == "."]))
        return text[:at] + text[at + 1 :]
    return text


_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_FLIPPED = {":= true": ":= false", ":= false": ":= true", "tool == zz).": "done0)."}
_FLIP = re.compile(r":= true|:= false|tool == zz\)\.|\w+\)\.$", re.MULTILINE)
_FLIP_TO = ["tool == zz).", "not done0).", "tool == tap)."]


def _words(text: str) -> list[str]:
    return _WORD.findall(text)


def _run(data: st.DataObject, start: str, file: str, steps: int) -> None:
    cache = CheckCache(results=2)
    text = start
    history = [text]
    _same(cache, text, file)
    for _ in range(steps):
        text = data.draw(_edit(text, history[-4:]))
        history.append(text)
        _same(cache, text, file)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data(), st.sampled_from(EXAMPLES))
def test_random_edits_of_the_examples_check_as_from_scratch(data: st.DataObject, path: Path):
    _run(data, path.read_bytes().decode("utf-8", "replace"), str(path), 8)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data(), st.integers(1, 4), st.booleans())
def test_random_edits_of_generated_programs_check_as_from_scratch(
    data: st.DataObject, blocks: int, params: bool
):
    _run(data, generated(blocks, params=params), "/tmp/hrcdsl-incremental.hrc", 10)


def test_an_edit_inside_one_schema_rechecks_only_that_schema():
    text = generated(40)
    file = "/tmp/hrcdsl-incremental.hrc"
    cache = CheckCache(results=0)
    _same(cache, text, file)
    before = cache.stats.rechecked
    for edit in (
        text.replace("[(go7,", "[(go7x,"),  # E201 in one schema
        text.replace("[(go7,", "[(go7 ,"),  # valid again, a new text
        text.replace("[(go7,", "[(go8 ,"),  # valid, another subtask
    ):
        _same(cache, edit, file)
    assert cache.stats.rechecked - before == 3  # one declaration per edit
    assert cache.stats.environment_kept == cache.stats.pass1_replayed == 3
    assert cache.stats.robot_reused == 3
    assert cache.stats.results_reused == 0
    # 121 instances (main, 40 tasks, 80 behaviors); each valid edit grounds only task7 anew
    assert cache.stats.instances_built == 121 + 2
    assert cache.stats.instances_reused == 120 + 119  # go8 for go7: go7 is no longer reached


def test_a_changed_declaration_rechecks_everything():
    text = generated(5)
    file = "/tmp/hrcdsl-incremental.hrc"
    cache = CheckCache(results=0)
    _same(cache, text, file)
    before = cache.stats.rechecked
    _same(cache, text.replace("var done3 = false", "var done3 = 1"), file)  # a type changes
    assert cache.stats.rechecked - before == len(check_source(text, file).modules[file].items)


def test_a_text_seen_before_returns_its_result_unless_an_include_changed(tmp_path: Path):
    lib = tmp_path / "lib.hrc"
    lib.write_text("behavior go monitor\n", "utf-8")
    main = tmp_path / "main.hrc"
    text = 'include "lib.hrc"\nschema(s, [(go, true)], true).\n'
    cache = CheckCache()
    first = cache.check(text, str(main))
    assert first.ok
    cache.check(text.replace("(go,", "(gox,"), str(main))
    assert cache.check(text, str(main)) is first
    assert cache.stats.results_reused == 1
    lib.write_text("behavior goo monitor\n", "utf-8")  # the include changed on disk
    again = cache.check(text, str(main))
    assert again is not first and not again.ok
    assert again.diagnostics == check_source(text, str(main)).diagnostics


@pytest.mark.parametrize("line", ['plugin "no.such.module"', "behavior b grasp(t0, 0.02)"])
def test_programs_reading_plugins_are_not_kept_by_text(line: str):
    text = generated(1) + line + "\n"
    file = "/tmp/hrcdsl-incremental.hrc"
    cache = CheckCache()
    first = cache.check(text, file)
    assert cache.check(text, file) is not first
    assert cache.check(text, file).diagnostics == check_source(text, file).diagnostics


def test_instances_grounded_with_other_tables_are_not_reused():
    # A grounds main with n = 1; B changes n and breaks a body (no expansion runs);
    # C fixes the body: same declarations as B, but not as A, so main is grounded anew
    a = (
        "resource arm\nvar k(1..2) = false\nparam n = 1\n"
        "schema(main, [(go, not k(n))], true).\nbehavior go monitor on arm\n"
    )
    b = a.replace("n = 1", "n = 3").replace("on arm", "on arm until zzz")
    c = b.replace("on arm until zzz", "on arm")
    cache = CheckCache(results=0)
    file = "/tmp/hrcdsl-incremental.hrc"
    for text in (a, b, c):
        _same(cache, text, file)
    assert [d.code for d in cache.check(c, file).diagnostics] == ["E503"]


def test_a_cycle_made_by_editing_one_schema_is_found():
    text = generated(4)
    file = "/tmp/hrcdsl-incremental.hrc"
    cache = CheckCache(results=0)
    _same(cache, text, file)
    looped = text.replace("[(go2,", "[(main,")  # main -> task2 -> main
    _same(cache, looped, file)
    assert "E306" in [d.code for d in cache.check(looped, file).diagnostics]
    selfloop = text.replace("[(go1,", "[(task1,")
    for t in (text, selfloop, text):
        _same(cache, t, file)


def test_an_edited_behavior_body_is_checked_when_pass_1_is_replayed():
    # the kept pass-1 state names the clauses pass 2 checks (not duplicates) by id: the
    # re-parsed behavior must be among them, or its new error goes unreported
    text = generated(3)
    file = "/tmp/hrcdsl-incremental.hrc"
    cache = CheckCache(results=0)
    _same(cache, text, file)
    edited = text.replace("behavior go1 reach t1", "behavior go1 reach basket")
    _same(cache, edited, file)
    assert cache.stats.pass1_replayed == 1
    assert "E202" in [d.code for d in cache.check(edited, file).diagnostics]


def test_a_parameter_still_read_by_a_reused_instance_stays_used():
    # ta and tb both read p; the edit stops ta reading it: tb (reused) still does, no W601
    a = (
        "resource arm\nparam p = 1\nvar k(1..2) = false\n"
        "schema(main, [(ta, true), (tb, true)], true).\n"
        "schema(ta, [(go, not k(p))], true).\nschema(tb, [(go, not k(p))], true).\n"
        "behavior go monitor on arm\n"
    )
    b = a.replace("schema(ta, [(go, not k(p))]", "schema(ta, [(go, not k(1))]")
    c = b.replace("schema(tb, [(go, not k(p))]", "schema(tb, [(go, not k(1))]")
    cache = CheckCache(results=0)
    file = "/tmp/hrcdsl-incremental.hrc"
    for text in (a, b, a, c, b):
        _same(cache, text, file)
    assert [d.code for d in cache.check(c, file).diagnostics] == ["W601"]


def test_every_one_character_edit_of_a_small_program_checks_as_from_scratch():
    # an "x" typed at, and a character deleted from, every offset: every chunk boundary,
    # keyword, line start and line break of the file (spliced parses, line counts kept)
    text = generated(2, params=False)
    file = "/tmp/hrcdsl-incremental.hrc"
    cache = CheckCache(results=0)
    _same(cache, text, file)
    for at in range(len(text) + 1):
        for edit in (text[:at] + "x" + text[at:], text[:at] + text[at + 1 :]):
            _same(cache, edit, file)
            _same(cache, text, file)
    # valid edits far from the previous one: a tab before a line, from the last line
    # back to the first, then forward
    now = text
    before = cache._splicing.spliced
    n = text.count("\n")
    for k in [*range(n - 1, -1, -2), *range(0, n, 3)]:
        at = [0, *(i + 1 for i, c in enumerate(now) if c == "\n")][k]
        now = now[:at] + "\t" + now[at:]
        _same(cache, now, file)
    assert cache._splicing.spliced - before == len(range(n - 1, -1, -2)) + len(range(0, n, 3))
