import os
import pickle
import subprocess
import sys

from hrcdsl.ltm import And, Arith, Compare, Condition, Const, Not, Or, Ref, Term


def test_term_key_is_canonical():
    assert str(Term("reached", (Term("hole", (1,)),))) == "reached(hole(1))"
    assert str(Term("tool")) == "tool"


def test_condition_compiles_and_reports_deps():
    c = Condition(
        And((Compare("==", Ref("tool", "atom"), Const("tap")), Not(Ref("busy", "bool")))),
        "tool == tap and not busy",
    )
    assert c.deps == {"tool", "busy"}
    assert c.evaluate({"tool": "tap", "busy": False}) is True
    assert c.evaluate({"tool": "drill", "busy": False}) is False


def test_empty_and_or_and_safe_division():
    assert Condition(And(()), "true").evaluate({}) is True
    assert Condition(Or(()), "false").evaluate({}) is False
    div = Condition(
        Compare(">", Arith("/", Const(1.0), Ref("x", "number")), Const(10.0)), "1/x > 10"
    )
    assert div.evaluate({"x": 0.0}) is True


def test_a_term_hashes_as_its_fields_and_pickles_without_its_hash():
    t = Term("go", (3, Term("t", (4,)), "home"))
    assert hash(t) == hash(("go", (3, Term("t", (4,)), "home")))  # the frozen dataclass's
    assert {t: 1}[Term("go", (3, Term("t", (4,)), "home"))] == 1
    assert hash(Term("go", (3,))) != hash(Term("go", (4,)))
    assert repr(Term("x")) == "Term(name='x', args=())"
    # another process hashes strings differently: the term made there keys this one's dicts
    code = (
        "import pickle, sys; from hrcdsl.ltm import Term; "
        "sys.stdout.buffer.write(pickle.dumps(Term('go', (3, Term('t', (4,)), 'home'))))"
    )
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, env=env, check=True)
    back = pickle.loads(out.stdout)
    assert back == t and hash(back) == hash(t) and {t: 1}[back] == 1
