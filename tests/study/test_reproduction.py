"""The reproduction as a test: a reduced study (4 people) against the paper's Table 3.

Paper (40 people): effort Passive 97.35, Guided 52.44 (0.54x), Proactive
29.20 N·s (0.30x); time 93.33 / 89.87 / 88.44 s. Issue 16 asks, with the
motor-control person (hrcdsl/sim/human.py, calibrated on the Passive row of
study seed 0 only): Proactive <= Guided <= Passive in time, Guided <= 0.60 x
and Proactive <= 0.40 x Passive in effort, Passive within ±25 % of the
paper's time and effort, and no run where the person holds more than the
yield bound against the robot.

Study seed 1 runs here (not the calibration seed; 12 closed-loop runs, each
person their own order; its 4 people are the first 4 of the 40-person study
of seed 1 in docs/study.md).
"""

from pathlib import Path

import pytest

from hrcdsl.runner import YIELD_TIME
from hrcdsl.study import StudyConfig, run_study

ROOT = Path(__file__).resolve().parents[2]
TAPPING = ROOT / "examples" / "tapping.hrc"
PEOPLE = 4


def means(study, metric):
    return {s.mode: getattr(s, metric).mean for s in study.summaries}


@pytest.fixture(scope="module")
def own_orders():
    return run_study(TAPPING, StudyConfig(people=PEOPLE, seed=1, trace_person=None))


@pytest.mark.slow
def test_every_run_accomplishes_the_task_in_the_persons_order(own_orders):
    assert len(own_orders.records) == 3 * PEOPLE
    bad = [(r.person, r.mode, r.error, r.accomplished, r.order, r.operator_order)
           for r in own_orders.records if not r.success]
    assert not bad, bad


@pytest.mark.slow
def test_effort_ratios_to_passive(own_orders):
    e = means(own_orders, "effort")
    assert e["guided"] <= 0.60 * e["passive"], e
    assert e["proactive"] <= 0.40 * e["passive"], e


@pytest.mark.slow
def test_time_ordering_and_the_mechanism_behind_it(own_orders):
    t = means(own_orders, "execution_time")
    assert t["proactive"] <= t["guided"] <= t["passive"], t
    # per person: whoever positions the tool into every hole themselves takes longest
    by = {(r.person, r.mode): r.execution_time for r in own_orders.records}
    for i in range(PEOPLE):
        assert by[(i, "passive")] > max(by[(i, "guided")], by[(i, "proactive")]), by


@pytest.mark.slow
def test_passive_time_is_near_the_papers_row_it_was_calibrated_on(own_orders):
    t = means(own_orders, "execution_time")
    assert abs(t["passive"] / 93.33 - 1) <= 0.25, t


@pytest.mark.slow
def test_passive_effort_is_within_a_quarter_of_the_papers(own_orders):
    e = means(own_orders, "effort")
    assert abs(e["passive"] / 97.35 - 1) <= 0.25, e


@pytest.mark.slow
def test_no_one_holds_the_yield_bound_against_the_robot(own_orders):
    worst = max(r.longest_push for r in own_orders.records)
    assert worst <= YIELD_TIME + 0.011, worst
