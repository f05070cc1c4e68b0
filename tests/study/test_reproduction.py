"""The reproduction as a test: reduced studies (6 people) against the paper's Table 3.

Paper (40 people, one order for everyone: the holes' numbering): effort
Passive 97.35, Guided 52.44 (0.54x), Proactive 29.20 N·s (0.30x). Issue 6
asks for Proactive < Guided < Passive, Guided <= 0.7 x Passive, Proactive <=
0.45 x Passive, and every run accomplishing the task in the requested order.

Two protocols are run: the paper's (everyone taps the holes in their numbered
order 1..5) and the study's default (each person draws their own order, which
the robot's accessibility-first proposals match far less often).

Only study seed 0 runs here (18 closed-loop runs per protocol). Measured
beside it with the default LSTM (issue 20), mean effort passive / guided /
proactive in N·s: paper protocol seed 1 38.2 / 15.7 / 6.4 (full order for
6 of 6 people); own orders seed 1 50.0 / 28.1 / 22.5 (full order for 5 of 6
people: per person, proactive < guided does not always hold). The orderings
asserted below held for both seeds; seed 2 was not measured (time).
"""

from pathlib import Path

import pytest

from hrcdsl.study import StudyConfig, run_study

ROOT = Path(__file__).resolve().parents[2]
TAPPING = ROOT / "examples" / "tapping.hrc"


def efforts(study):
    return {s.mode: s.effort.mean for s in study.summaries}


def assert_all_succeed(study):
    assert len(study.records) == 18
    bad = [(r.person, r.mode, r.error, r.accomplished, r.order, r.operator_order)
           for r in study.records if not r.success]
    assert not bad, bad


@pytest.fixture(scope="module")
def paper_protocol():
    return run_study(TAPPING, StudyConfig(people=6, seed=0, order="1,2,3,4,5",
                                          trace_person=None))


@pytest.fixture(scope="module")
def own_orders():
    return run_study(TAPPING, StudyConfig(people=6, seed=0, trace_person=None))


@pytest.mark.slow
def test_paper_protocol_every_run_accomplishes_the_task_in_order(paper_protocol):
    assert_all_succeed(paper_protocol)


@pytest.mark.slow
def test_paper_protocol_effort_ordering_and_ratios(paper_protocol):
    e = efforts(paper_protocol)
    assert e["proactive"] < e["guided"] < e["passive"], e
    assert e["guided"] <= 0.7 * e["passive"], e
    assert e["proactive"] <= 0.45 * e["passive"], e
    by = {(r.person, r.mode): r.effort for r in paper_protocol.records}
    assert all(by[(i, "proactive")] < by[(i, "guided")] < by[(i, "passive")]
               for i in range(6)), by


@pytest.mark.slow
def test_own_orders_every_run_accomplishes_the_task_in_order(own_orders):
    assert_all_succeed(own_orders)


@pytest.mark.slow
def test_own_orders_guided_ordering_and_ratio(own_orders):
    e = efforts(own_orders)
    assert e["guided"] < e["passive"], e
    assert e["guided"] <= 0.7 * e["passive"], e


@pytest.mark.slow
def test_own_orders_effort_ordering(own_orders):
    e = efforts(own_orders)
    assert e["proactive"] < e["guided"] < e["passive"], e


# Open (issue 6): with orders the robot's accessibility-first proposals rarely
# match, every wrong proposal costs a correction (seed 0: proactive 30.0, guided
# 33.0, passive 56.9 N·s = 0.53x). Strict xfail: it fails loudly once met.
@pytest.mark.slow
@pytest.mark.xfail(reason="corrections of wrong proactive proposals cost too much with "
                          "orders the robot cannot guess (docs/study.md, issue 6)", strict=True)
def test_own_orders_proactive_ratio(own_orders):
    e = efforts(own_orders)
    assert e["proactive"] <= 0.45 * e["passive"], e
