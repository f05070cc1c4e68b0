"""Questions about the task's structure, asked of the executive's node views."""

from dataclasses import replace
from pathlib import Path

import pytest

from hrcdsl.errors import UsageError
from hrcdsl.executive import Executive
from hrcdsl.executive.programs import tapping_program
from hrcdsl.executive.structure import (
    check_order,
    finish_capacity,
    finished_targets,
    index,
    order_problem,
    visit_groups,
)

ROOT = Path(__file__).resolve().parents[2]
TASK = "tapping/tappingTask({i})"
APPROACH = TASK + "/approach({i})"
TAP = TASK + "/executeTapping({i})"


@pytest.fixture(scope="module")
def views():
    return index(Executive(tapping_program()).views())


def _done(views, *ids):
    """The views with ``ids`` accomplished (and their descendants' ancestor flag)."""
    out = dict(views)
    for nid in ids:
        out[nid] = replace(out[nid], accomplished=True)
    for nid in ids:
        stack = list(out[nid].children)
        while stack:
            c = stack.pop()
            out[c] = replace(out[c], ancestor_accomplished=True)
            stack.extend(out[c].children)
    return out


def test_a_hole_is_finished_by_its_tap_not_by_the_approach(views):
    a1, t1 = APPROACH.format(i=1), TAP.format(i=1)
    assert finished_targets(_done(views, a1), [a1]) == []
    assert finished_targets(_done(views, a1, t1), [t1]) == [(t1, "hole(1)")]


def test_no_newly_accomplished_node_finishes_nothing(views):
    assert finished_targets(views, []) == []


def test_each_behavior_finishes_its_target_once(views):
    a1, t1 = APPROACH.format(i=1), TAP.format(i=1)
    assert finished_targets(_done(views, a1, t1), [t1], seen={t1}) == []


def test_a_target_is_credited_once_per_tick(views):
    a2, t2 = APPROACH.format(i=2), TAP.format(i=2)
    got = finished_targets(_done(views, a2, t2), [a2, t2])
    assert got == [(a2, "hole(2)")]  # the approach comes first; its sibling tap is no longer open


def test_a_behavior_in_a_task_finished_earlier_does_not_count(views):
    task, a3, t3 = TASK.format(i=3), APPROACH.format(i=3), TAP.format(i=3)
    got = _done(views, task, a3, t3)
    assert finished_targets(got, [a3]) == []  # the task was accomplished before this tick
    assert finished_targets(got, [task, t3]) == [(t3, "hole(3)")]  # ... or now, with it


def test_non_target_behaviors_finish_nothing(views):
    mon = TASK.format(i=1) + "/monitorTapping(1)"
    assert finished_targets(_done(views, mon), [mon]) == []


def test_visit_groups_and_capacity_of_a_shared_basket():
    from hrcdsl.lang import load

    pick = Executive(load(ROOT / "examples" / "pick_two.hrc")).views()
    assert sorted(visit_groups(pick)) == [("object(1)", "basket"), ("object(2)", "basket")]
    cap = finish_capacity(pick)
    assert cap["basket"] == 2 and cap["object(1)"] == cap["object(2)"] == 1


def test_each_hole_tapped_once_has_no_visit_groups(views):
    assert visit_groups(views.values()) is None
    assert finish_capacity(views.values()) == {f"hole({i})": 1 for i in range(1, 6)}


def test_an_order_listing_a_target_too_often_is_refused(views):
    vs = list(views.values())
    assert order_problem(vs, ["hole(1)", "hole(2)"]) is None
    msg = "--operator lists hole(1) 2 times, but the task finishes it once"
    assert order_problem(vs, ["hole(1)", "hole(1)"]) == msg
    with pytest.raises(UsageError, match=r"finishes it once"):
        check_order(vs, ["hole(1)", "hole(1)"])
    check_order(vs, ["hole(3)"])


def test_why_unfinished_names_the_postcondition_releaser_and_contention(views):
    from hrcdsl.executive.structure import why_unfinished

    root = "tapping"
    a1, a2 = APPROACH.format(i=1), APPROACH.format(i=2)
    lines = why_unfinished(views, root, {"arm": a2}, "hole(1)")
    assert lines[0].startswith("the root's postcondition `")
    assert any(line.startswith("approach(1) on hole(1) loses the contention for arm to "
                               "approach(2)") for line in lines), lines
    assert any("executeTapping(1) on hole(1) is not released: its releaser `" in line
               for line in lines), lines
    got = why_unfinished(_done(views, TASK.format(i=1)), root, {"arm": None}, "hole(1)")
    assert got[-1] == "no open reach or tap behavior is left on the person's next target hole(1)"
    assert why_unfinished(_done(views, root), root, {}, None) == ()
    assert a1 in views
