"""The reproduction as a test: a reduced study (6 people) keeps the paper's Table 3 ordering.

Paper (40 people): effort Passive 97.35, Guided 52.44 (0.54x), Proactive
29.20 N·s (0.30x). Asserted here: Proactive < Guided < Passive, Guided <=
0.7 x Passive, Proactive <= 0.45 x Passive, and every run accomplishes the
task in the person's requested order.
"""

from pathlib import Path

import pytest

from hrcdsl.study import StudyConfig, run_study

ROOT = Path(__file__).resolve().parents[2]
TAPPING = ROOT / "examples" / "tapping.hrc"


@pytest.fixture(scope="module")
def study():
    return run_study(TAPPING, StudyConfig(people=6, seed=0, trace_person=None))


@pytest.mark.slow
def test_every_run_accomplishes_the_task_in_the_requested_order(study):
    assert len(study.records) == 18
    bad = [(r.person, r.mode, r.error, r.accomplished, r.order, r.operator_order)
           for r in study.records if not r.success]
    assert not bad, bad


@pytest.mark.slow
def test_assistance_lowers_effort_as_in_table_3(study):
    effort = {s.mode: s.effort.mean for s in study.summaries}
    assert effort["proactive"] < effort["guided"] < effort["passive"], effort
    assert effort["guided"] <= 0.7 * effort["passive"], effort
    assert effort["proactive"] <= 0.45 * effort["passive"], effort


@pytest.mark.slow
def test_every_person_pushes_less_with_proactive_assistance(study):
    by = {(r.person, r.mode): r.effort for r in study.records}
    assert all(by[(i, "proactive")] < by[(i, "passive")] for i in range(6)), by
