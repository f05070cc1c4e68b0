"""Every shipped example runs headless to accomplishment with its default simulated operator.

The operator's order and what counts as a finished target follow the task:
a waypoint is finished by the reach that visits it, a hole by its tap (not
the approach), an object by its grasp and the basket by each drop; a basket
that every pick-and-place drops into is visited once per object.
"""

import re
from pathlib import Path

import pytest
import torch

from hrcdsl.executive.structure import visit_groups
from hrcdsl.lang import load
from hrcdsl.runner import RunConfig, run
from hrcdsl.sim.operator import default_order

ROOT = Path(__file__).resolve().parents[2]

torch.set_num_threads(1)


@pytest.mark.slow
@pytest.mark.parametrize("name, mode", [
    ("waypoints", "proactive"), ("waypoints", "guided"), ("waypoints", "passive"),
    ("pick_two", "proactive"), ("pick_two", "guided"), ("pick_two", "passive"),
])
def test_example_accomplishes_in_the_operators_order(name, mode):
    r = run(load(ROOT / "examples" / f"{name}.hrc"), RunConfig(mode=mode, seed=0, duration=60.0))
    assert r.accomplished, (name, mode, r.order, r.operator_order)
    assert r.order == r.operator_order
    assert r.execution_time < 30.0


@pytest.mark.slow
def test_pick_two_with_an_explicit_order_that_revisits_the_basket():
    program = load(ROOT / "examples" / "pick_two.hrc")
    r = run(program, RunConfig(mode="proactive", seed=0, duration=60.0, operator="2,3,1,3"))
    assert r.accomplished
    assert r.order == ("object(2)", "basket", "object(1)", "basket")


def test_default_order_visits_a_shared_target_once_per_task_and_is_seeded():
    from hrcdsl.executive import Executive

    pick = Executive(load(ROOT / "examples" / "pick_two.hrc"))
    keys = ["object(1)", "object(2)", "basket"]
    orders = {default_order(keys, s, visit_groups(pick.views())) for s in range(8)}
    assert orders == {("object(1)", "basket", "object(2)", "basket"),
                      ("object(2)", "basket", "object(1)", "basket")}
    tapping = load(ROOT / "examples" / "tapping.hrc")
    keys = list(tapping.targets)
    got = default_order(keys, 0, visit_groups(Executive(tapping).views()))
    assert sorted(got) == sorted(keys) and got == ("hole(3)", "hole(5)", "hole(4)", "hole(1)",
                                                   "hole(2)")  # a permutation, as before


@pytest.mark.parametrize("name, order, match", [
    ("tapping", "1,2,1", "lists hole(1) 2 times, but the task finishes it once"),
    ("pick_two", "1,3,2,3,3", "lists basket 3 times, but the task finishes it 2 times"),
])
def test_an_order_the_task_cannot_finish_is_refused_before_the_run(name, order, match):
    from hrcdsl.errors import UsageError

    with pytest.raises(UsageError, match=re.escape(match)):
        run(load(ROOT / "examples" / f"{name}.hrc"), RunConfig(operator=order, duration=1.0))


@pytest.mark.slow
def test_a_pick_two_study_draws_object_basket_orders_and_finishes_them():
    from hrcdsl.study import StudyConfig, run_study

    res = run_study(ROOT / "examples" / "pick_two.hrc",
                    StudyConfig(people=3, modes=("proactive",), duration=60.0,
                                trace_person=None, workers=1))
    for r in res.records:
        assert r.success, (r.person, r.order, r.operator_order, r.error)
        o = r.operator_order
        assert len(o) == 4 and o[1] == o[3] == "basket" and {o[0], o[2]} == {"object(1)",
                                                                            "object(2)"}
