"""Releaser evaluation edges that mutation testing found unpinned (issue 20, item 3)."""

import dataclasses

import pytest

from hrcdsl.ltm import Arith, Compare, Condition, Const, Ref


@pytest.mark.parametrize(
    "a,b,want",
    [(6.0, 3.0, 2.0), (-6.0, 3.0, -2.0), (6.0, -3.0, -2.0), (1.0, 0.0, float("inf")),
     (-1.0, 0.0, float("-inf")), (0.0, 0.0, 0.0), (0.5, 0.0, float("inf")),
     (-0.5, 0.0, float("-inf"))],
)
def test_division_in_a_condition_never_raises(a, b, want):
    quot = Arith("/", Ref("a", "number"), Ref("b", "number"))
    c = Condition(Compare("==", quot, Ref("w", "number")), "a / b == w")
    assert c.evaluate({"a": a, "b": b, "w": want}) is True
    q = Condition(Compare(">", quot, Const(0.0)), "a / b > 0")
    assert q.evaluate({"a": a, "b": b}) is (want > 0)


def test_conditions_are_frozen_values():
    c = Condition(Ref("x", "bool"), "x")
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.text = "y"  # type: ignore[misc]
    assert c == Condition(Ref("x", "bool"), "x")  # the compiled function does not take part
    assert "evaluate" not in repr(c)
    t = c.true()  # a static method: callable on an instance too
    assert t.span is None and t.evaluate({}) is True
