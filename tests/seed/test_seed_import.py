"""``hrcdsl import seed``: SEED's long-term memory (Prolog) -> .hrc (docs/seed.md)."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.cli import main
from hrcdsl.lang import check_source
from hrcdsl.lang.seed import SeedImportError, import_seed, parse_behavior_map, read_clauses
from hrcdsl.ltm import Term

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "seed" / "pick_place.pl"
MAP = ROOT / "examples" / "seed" / "pick_place.toml"

HAND = """:- op(500, xfy, .).
:- op(600, fx, -).
schema(alive, [[work(cup), 2, ["TRUE"]], [work(spoon), 0.5, [cup.done, -arm.busy]]]).
schema(work(O), [[step(O), 1, [O.ready]]]).
goal(work(O), [O.done]).
schema(step(_), []).
"""
LISTING = """schema(alive, [[work(cup), 2, ["TRUE"]],
    [work(spoon), 0.5, [[cup|done], -([arm|busy])]]]).
schema(work(_1), [[step(_1), 1, [[_1|ready]]]]).
goal(work(_2), [[_2|done]]).
schema(step(_3), []).
"""


def _ok(text: str):
    res = check_source(text, "<import>")
    assert res.ok, [d.message for d in res.errors]
    return res.program


def _codes(r):
    return r.codes


def test_both_key_forms_give_the_same_program():
    a = import_seed(HAND, "hand.pl")
    b = import_seed(LISTING, "listing.pl")
    for r in (a, b):
        p, c = _ok(r.text), r.codes
        top = p.instantiate(Term("alive", ()))
        assert [str(s.term) for s in top.subtasks] == [f"work({c['cup']})", f"work({c['spoon']})"]
        assert [s.weight for s in top.subtasks] == [2.0, 0.5]
        assert top.subtasks[1].releaser.deps == {
            f"wm({c['cup']},{c['done']})",
            f"wm({c['arm']},{c['busy']})",
        }
        w = p.instantiate(Term("work", (c["spoon"],)))
        assert w.postcondition is not None
        assert w.postcondition.deps == {f"wm({c['spoon']},{c['done']})"}
        assert w.subtasks[0].releaser.deps == {f"wm({c['spoon']},{c['ready']})"}
    assert a.codes == b.codes
    assert a.stats.read == 6 and a.stats.dropped == 0
    assert b.stats.read == 4 and b.stats.dropped == 0


def test_no_goal_is_never_accomplished_and_leaves_become_monitors_said_in_the_header():
    r = import_seed(HAND, "hand.pl")
    p = _ok(r.text)
    top = p.instantiate(Term("alive", ()))
    assert top.postcondition is not None and top.postcondition.text == "false"
    assert "leaves are 'monitor' behaviors because no behavior map was given" in r.text
    assert r.text.startswith("% Imported from the SEED long-term memory hand.pl")
    leaf = p.instantiate(Term("step", (1,)))
    assert leaf.behavior is not None and leaf.behavior.primitive == "monitor"


def test_goal_specialised_by_head_is_first_match():
    src = """schema(alive, [[g(open), 1, ["TRUE"]], [g(close), 1, ["TRUE"]],
    [g(other), 1, ["TRUE"]]]).
schema(g(_), []).
goal(g(open), [hand.free]).
goal(g(close), [-hand.free]).
"""
    r = import_seed(src, "g.pl")
    p = _ok(r.text)
    c = r.codes
    key = f"wm({c['hand']},{c['free']})"

    def done(arg: str, free: bool) -> bool:
        b = p.instantiate(Term("g", (c[arg],))).behavior
        assert b is not None and b.completion is not None
        return bool(b.completion.evaluate({key: free}))

    assert done("open", True) and not done("open", False)
    assert done("close", False) and not done("close", True)
    assert not done("other", True) and not done("other", False)  # no goal: never


def test_specialised_schema_clause_wins_over_the_general_one():
    src = """schema(alive, [[give(cup, human), 1, ["TRUE"]], [give(cup, table), 1, ["TRUE"]]]).
schema(give(Obj, human), [[hand(Obj), 1, ["TRUE"]]]).
schema(give(_, _), []).
schema(hand(_), []).
"""
    r = import_seed(src, "s.pl")
    assert any(w.code == "S206" and w.span.line == 3 for w in r.warnings)
    p = _ok(r.text)
    top = p.instantiate(Term("alive", ()))
    assert [s.term.name for s in top.subtasks] == ["give_1", "give_2"]


def test_every_dropped_construct_is_warned_with_its_line():
    src = """:- dynamic schema/2.
:- ['other.prolog'].
schema(alive, [[a, 1, ["TRUE"]], [b(X), 1, ["TRUE"]]]).
schema(en(S), [[a, 1, ["TRUE"]]]) :- string(S).
landmark(red, 1, 2).
updateSchema(I) :- retract(schema(I, _)), asserta(schema(I, [])).
schema(a, []).
schema(b(_), []).
goal(a, [hand.Y]).
goal(nothing, [x.y]).
schema(set(_, _, _), []).
schema(c, [[a, 1, ["foo"]]]).
"""
    r = import_seed(src, "d.pl")
    got = {(w.code, w.span.line) for w in r.warnings}
    assert {
        ("S201", 1),
        ("S201", 2),
        ("S205", 3),
        ("S202", 4),
        ("S203", 5),
        ("S203", 6),
        ("S209", 9),
        ("S214", 10),
        ("S213", 11),
        ("S208", 12),
    } <= got
    assert all(w.span.file == "d.pl" for w in r.warnings)
    assert r.stats.read == 12 and r.stats.dropped == 6 and r.stats.mapped == 6
    _ok(r.text)


def test_the_reader_handles_quoted_atoms_operators_and_comments():
    cs = read_clauses("""/* block */ :- op(700, xfx, ===>).
'Quoted atom'(x) ===> "s". % trailing
a :- b, (c ; d), \\+ e.
""")
    assert len(cs) == 3
    assert cs[1].term.name == "===>" and cs[1].term.args[0].name == "Quoted atom"


@pytest.mark.parametrize(
    "text, match",
    [
        ("schema(a, [[b, 1, [x]]]", "expected '\\)' \\(to close the '\\(' at 1:7"),
        ("schema(a, [[b, 1, [x]).", "to close the '\\[' at 1:"),
        ("this is not prolog at all.", "expected an operator"),
        ("schema(" * 10_000 + "a" + ")" * 10_000 + ".", "nested deeper than 1000"),
        ("schema(a, []).\x00\x01\x02", "binary file"),
    ],
)
def test_bad_input_is_a_clean_located_diagnostic(text, match):
    with pytest.raises(SeedImportError, match=match) as err:
        import_seed(text, "bad.pl")
    assert err.value.diagnostic.span.line >= 1


def test_bad_input_exits_2_on_the_command_line(tmp_path, capsys):
    cases = {
        "unbalanced.pl": b"schema(a, [[b, 1, [x.y]]).\n",
        "binary.pl": bytes(range(256)),
        "notprolog.pl": b"<html><body>hello</body></html>\n",
        "deep.pl": b"schema(" * 10_000 + b"a" + b")" * 10_000 + b".\n",
        "huge.pl": b"% x\n" * 5_000_001,
        "empty.pl": b"",
    }
    for name, data in cases.items():
        f = tmp_path / name
        f.write_bytes(data)
        assert main(["import", "seed", str(f)]) == 2, name
        err = capsys.readouterr().err
        assert "Traceback" not in err and err.strip(), name
    assert main(["import", "seed", str(tmp_path / "missing.pl")]) == 2
    bad_map = tmp_path / "m.toml"
    bad_map.write_text("[behaviors.x]\nprimitive = 'jump'\n")
    assert main(["import", "seed", str(EXAMPLE), "--behaviors", str(bad_map)]) == 2
    assert "primitive must be one of" in capsys.readouterr().err


def test_the_example_imports_and_checks_clean(tmp_path, capsys):
    out = tmp_path / "pp.hrc"
    assert main(["import", "seed", str(EXAMPLE), "--behaviors", str(MAP), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "12 clauses read, 12 mapped, 0 dropped (0 warnings)" in err
    res = check_source(out.read_text(), str(out))
    assert res.ok and not res.diagnostics
    prog = res.program
    assert sorted(prog.targets) == ["basket", "object(1)", "object(3)"]


# ------------------------------------------------------------------ round trip

_ATOMS = ["p", "q", "r"]


def _lit(draw, allow_var: bool):
    """One releaser/goal literal: ("true",) or (neg, slot1, slot2) plus its SEED text."""
    if draw(st.integers(0, 4)) == 0:
        return ("true",), '"TRUE"'
    a = "X" if allow_var and draw(st.booleans()) else draw(st.sampled_from(_ATOMS))
    b = draw(st.sampled_from(_ATOMS))
    neg = draw(st.booleans())
    key = f"{a}.{b}" if draw(st.booleans()) else f"[{a}|{b}]"
    text = (f"-{key}" if "." in key else f"-({key})") if neg else key
    return ("neg" if neg else "key", a, b), text


@st.composite
def _ltm(draw):
    """Random SEED clause sets: schemas over leaves, one parameterised schema par(X) whose
    releasers and goal use X.b keys, weights, releasers in both key forms, goals."""
    n = draw(st.integers(1, 4))
    leaves = [f"l{i}" for i in range(draw(st.integers(1, 3)))]
    clauses, spec, goals = [], {}, {}
    for i in range(n + 1):
        param = i == n  # the last one is par(X)
        name = "par" if param else ("alive" if i == 0 else f"s{i}")
        kids = [f"s{j}" for j in range(i + 1, n)] + leaves + ([] if param else ["par"])
        entries = []
        for _ in range(draw(st.integers(1, 3))):
            sub = draw(st.sampled_from(kids))
            arg = draw(st.sampled_from(_ATOMS)) if sub == "par" else None
            w = draw(st.sampled_from([0, 0.5, 1, 1.5, 2]))
            lits = [_lit(draw, param) for _ in range(draw(st.integers(0, 3)))]
            entries.append((sub, arg, w, lits))
        spec[name] = entries
        body = ", ".join(
            f"[{s}{'(' + a + ')' if a else ''}, {w}, [{', '.join(t for _, t in lits)}]]"
            for s, a, w, lits in entries
        )
        head = "par(X)" if param else name
        clauses.append(f"schema({head}, [{body}]).")
        if draw(st.booleans()):
            glits = [_lit(draw, param) for _ in range(draw(st.integers(1, 2)))]
            goals[name] = glits
            clauses.append(f"goal({head}, [{', '.join(t for _, t in glits)}]).")
    clauses += [f"schema({lf}, [])." for lf in leaves]
    return "\n".join(clauses) + "\n", spec, goals


def _truth(lits, world, x):
    def val(lit):
        if lit[0] == "true":
            return True
        a = x if lit[1] == "X" else lit[1]
        v = world[(a, lit[2])]
        return v if lit[0] == "key" else not v

    return all(val(lit) for lit, _ in lits)


@settings(max_examples=40, deadline=None)
@given(_ltm(), st.integers(0, 2**9 - 1))
def test_round_trip_hierarchy_weights_releasers_and_goals(ltm, bits):
    text, spec, goals = ltm
    r = import_seed(text, "rt.pl")
    prog = _ok(r.text)
    c = r.codes
    keys = list(itertools.product(_ATOMS, _ATOMS))
    world = {k: bool(bits >> i & 1) for i, k in enumerate(keys)}
    wm = {f"wm({c[a]},{c[b]})": v for (a, b), v in world.items() if a in c and b in c}
    instances = [(name, None) for name in spec if name != "par"]
    instances += [("par", x) for x in _ATOMS if x in c]
    for name, x in instances:
        inst = prog.instantiate(Term(name, (c[x],) if x else ()))
        entries = spec[name]
        assert [s.term.name for s in inst.subtasks] == [e[0] for e in entries]
        assert [s.term.args for s in inst.subtasks] == [(c[e[1]],) if e[1] else () for e in entries]
        assert [s.weight for s in inst.subtasks] == [float(e[2]) for e in entries]
        for sub, (_, _, _, lits) in zip(inst.subtasks, entries, strict=True):
            assert bool(sub.releaser.evaluate(wm)) == _truth(lits, world, x), sub.releaser.text
        assert inst.postcondition is not None
        want = _truth(goals[name], world, x) if name in goals else False  # no goal: never
        assert bool(inst.postcondition.evaluate(wm)) == want, inst.postcondition.text


def test_the_behavior_map_in_the_docs_parses():
    import re

    block = re.findall(r"```toml\n(.*?)```", (ROOT / "docs" / "seed.md").read_text(), re.S)[0]
    bmap = parse_behavior_map(block, "docs/seed.md")
    assert bmap.leaves["grasp"].primitive == "tap"
    assert bmap.targets[0].term == "object(cup)"


# ------------------------------------------------------------------ the example runs


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["proactive", "guided", "passive"])
def test_imported_example_is_accomplished_in_every_mode(mode, tmp_path):
    from hrcdsl.lang import load
    from hrcdsl.runner import RunConfig, run

    bmap = parse_behavior_map(MAP.read_text(), str(MAP))
    out = tmp_path / "pp.hrc"
    out.write_text(import_seed(EXAMPLE.read_text(), str(EXAMPLE), bmap).text)
    r = run(load(out), RunConfig(mode=mode, seed=0, duration=60.0))
    assert r.accomplished, (mode, r.order, r.operator_order)


def test_the_shipped_imported_example_is_up_to_date():
    bmap = parse_behavior_map(MAP.read_text(), str(MAP))
    fresh = import_seed(EXAMPLE.read_text(), "examples/seed/pick_place.pl", bmap).text
    assert (ROOT / "examples" / "seed" / "pick_place.hrc").read_text() == fresh


_PROLOGISH = st.text(
    alphabet=st.sampled_from(list("schema(goal,[]|).-\"'%/*\n _XaT1.5:!;{}`\\\\é")), max_size=80
)


@settings(max_examples=300, deadline=None)
@given(st.one_of(_PROLOGISH, st.text(max_size=60)))
def test_any_text_imports_or_gives_one_clean_diagnostic(text):
    try:
        r = import_seed(text, "fuzz.pl")
    except SeedImportError as exc:
        d = exc.diagnostic
        assert d.code.startswith("S1") and d.span.line >= 1 and d.span.column >= 1
        return
    assert check_source(r.text, "<import>").ok


def test_non_ascii_atoms_are_escaped_into_valid_names():
    r = import_seed(
        'schema(alive, [[caffè(città), 1, ["TRUE"]]]).\nschema(caffè(_), []).\n', "u.pl"
    )
    prog = _ok(r.text)
    assert [s.term.name for s in prog.instantiate(Term("alive", ())).subtasks] == ["caffxe8"]


def test_a_cycle_is_broken_at_the_entry_that_closes_it():
    src = """schema(alive, [[a, 1, ["TRUE"]]]).
schema(a, [[b, 1, ["TRUE"]], [l, 1, ["TRUE"]]]).
schema(b, [[a, 1, ["TRUE"]], [l, 1, ["TRUE"]]]).
schema(l, []).
"""
    r = import_seed(src, "cyc.pl")
    assert [(w.code, w.span.line) for w in r.warnings] == [("S216", 3)]
    prog = _ok(r.text)
    assert [s.term.name for s in prog.instantiate(Term("b", ())).subtasks] == ["l"]


def test_a_variable_call_into_constant_only_clauses_is_guarded():
    src = """schema(alive, [[use(tea), 1, ["TRUE"]], [use(milk), 1, ["TRUE"]]]).
schema(use(O), [[object(O), 1, ["TRUE"]]]).
schema(object(tea), []).
schema(object(coffee), []).
"""
    r = import_seed(src, "obj.pl")
    assert any(w.code == "S206" and w.span.line == 2 for w in r.warnings)
    prog = _ok(r.text)
    c = r.codes
    subs = prog.instantiate(Term("use", (c["tea"],))).subtasks
    assert [(s.term.name, s.releaser.evaluate({})) for s in subs] == [
        ("object_1", True),
        ("object_2", False),
    ]
    milk = prog.instantiate(Term("use", (c["milk"],))).subtasks  # no clause: never released
    assert not any(s.releaser.evaluate({}) for s in milk)


def test_a_clause_that_is_never_chosen_is_dropped_with_its_line():
    src = 'schema(alive, [[l(a), 1, ["TRUE"]]]).\nschema(l(_), []).\nschema(l(a), []).\n'
    r = import_seed(src, "dup.pl")
    assert [(w.code, w.span.line) for w in r.warnings] == [("S215", 3)]
    assert r.stats.dropped == 1
    _ok(r.text)


def test_nothing_importable_is_an_error_that_keeps_the_warnings():
    with pytest.raises(SeedImportError, match="none of the 1 schema/2 facts") as err:
        import_seed("schema(f(g(X)), [[a, 1, []]]).\n", "none.pl")
    assert [w.code for w in err.value.warnings] == ["S207"]
