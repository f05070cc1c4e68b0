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
