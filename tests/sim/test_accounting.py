"""Honest accounting (issue 16 item 2): credit, the order line, orders the task cannot follow."""

from pathlib import Path

import numpy as np
import pytest

from hrcdsl.errors import UsageError
from hrcdsl.executive import Executive
from hrcdsl.executive.orders import dry_run, feasible_order
from hrcdsl.executive.structure import visit_groups
from hrcdsl.lang import load
from hrcdsl.runner import RunConfig, RunResult, run, summary_lines
from hrcdsl.sim.operator import SimulatedOperator, default_order

DATA = Path(__file__).resolve().parent / "data"
ROOT = Path(__file__).resolve().parents[2]


def _result(order, operator_order, accomplished):
    return RunResult(accomplished=accomplished, order=order, operator_order=operator_order,
                     execution_time=1.0, effort=0.0, protective_stops=0, faults=0,
                     wrong_approaches=0, ticks=1, sim_time=1.0, wall_time=1.0, mode="proactive",
                     balance=0.5, intention="none", robot="iiwa")


def test_the_order_line_of_an_unfinished_run_in_order_so_far():
    line = summary_lines(_result(("hole(3)",), ("hole(3)", "hole(5)", "hole(1)"), False))[1]
    assert line.endswith("hole(3) (1 of the operator's 3, in their order so far)")
    line = summary_lines(_result(("hole(5)",), ("hole(3)", "hole(5)"), False))[1]
    assert line.endswith("(NOT in the operator's order)")
    line = summary_lines(_result(("hole(3)", "hole(5)"), ("hole(3)", "hole(5)"), True))[1]
    assert line.endswith("(in the operator's order)")


def test_an_unfinished_run_says_why():
    lines = summary_lines(RunResult(**{**_result((), ("hole(1)",), False).__dict__,
                                       "why": ("a reason",)}))
    assert lines[-2:] == ["why not accomplished:", "  - a reason"]


@pytest.mark.parametrize("file, order, match", [
    (DATA / "disabled_go2.hrc", "1,2", "2nd target p(2) cannot be finished then: behavior go2 is "
                                       "not released: its releaser `false` is false"),
    (ROOT / "examples" / "tapping.hrc", "1,2", "does not accomplish the task: after it "
                                               "`all I in 1..5: tapped(I)` is still false; "
                                               "still open: hole(3), hole(4), hole(5)"),
    (ROOT / "examples" / "pick_two.hrc", "3,1,3,2", "1st target basket cannot be finished then"),
    (DATA / "sequence.hrc", "2,1,3", "1st target hole(2) cannot be finished then: behavior "
                                     "tapIt(2) is not released: its releaser `tapped(1)` is false"),
    (DATA / "shared.hrc", "1,3,2,3", "accomplished after the first 3 targets of --operator's "
                                     "order; the rest (hole(3)) is never asked for"),
])
def test_an_order_the_task_cannot_follow_is_refused_before_the_run(file, order, match):
    with pytest.raises(UsageError, match=match.replace("(", r"\(").replace(")", r"\)")
                       .replace("`", "`").replace(".", r"\.")):
        run(load(file), RunConfig(operator=order, duration=0.01))


def test_orders_the_task_can_follow_pass_the_dry_run():
    assert dry_run(load(ROOT / "examples" / "pick_two.hrc"),
                   ("object(2)", "basket", "object(1)", "basket")).problem is None
    assert dry_run(load(DATA / "sequence.hrc"), ("hole(1)", "hole(2)", "hole(3)")).accomplished


@pytest.mark.parametrize("name", ["sequence", "shared"])
def test_default_orders_respect_releasers_and_shared_subtasks(name):
    program = load(DATA / f"{name}.hrc")
    keys = list(program.targets)
    for seed in range(3):
        order = run(program, RunConfig(seed=seed, duration=0.01, intention="none")).operator_order
        assert dry_run(program, order).problem is None, (seed, order)
        if name == "sequence":
            assert order == ("hole(1)", "hole(2)", "hole(3)")
        else:
            assert sorted(order) == sorted(keys)  # the shared hole(3) once: the task needs no more
    assert feasible_order(program, 0) is not None


def test_the_drawn_order_of_a_shared_subtask_lists_it_once_per_task():
    program = load(DATA / "shared.hrc")
    drawn = default_order(list(program.targets), 0, visit_groups(Executive(program).views()))
    assert drawn.count("hole(3)") == 2  # what the runner cuts to the needed prefix
    assert dry_run(program, drawn).used == 3


def test_a_task_no_order_accomplishes_has_no_feasible_order():
    assert feasible_order(load(DATA / "disabled_go2.hrc"), 0) is None


@pytest.mark.slow
def test_a_target_is_credited_only_when_a_behavior_on_it_accomplishes():
    program = load(DATA / "disabled_go2.hrc")
    targets = {k: np.asarray(t.position, dtype=float) for k, t in program.targets.items()}
    person = SimulatedOperator(targets, ("p(1)", "p(2)"), seed=0)
    r = run(program, RunConfig(duration=5.0, intention="none"), operator=person)
    assert r.order == ("p(1)",)  # the hand takes the end effector through p(2): go2 never ran
    assert not r.accomplished
    assert any("go2" in w and "not released" in w for w in r.why), r.why
