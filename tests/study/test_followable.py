"""Study people get orders their task can follow (issue 16 item 2)."""

from pathlib import Path

import pytest

from hrcdsl.errors import UsageError
from hrcdsl.executive.orders import dry_run
from hrcdsl.lang import load
from hrcdsl.study.execute import fixed_order, followable
from hrcdsl.study.population import sample_population

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "sim" / "data"


def test_orders_the_releasers_forbid_are_replaced_and_tapping_orders_kept():
    seq = load(DATA / "sequence.hrc")
    people = followable(seq, sample_population(6, 0, list(seq.targets)))
    assert {p.order for p in people} == {("hole(1)", "hole(2)", "hole(3)")}
    tapping = load(ROOT / "examples" / "tapping.hrc")
    drawn = sample_population(6, 0, list(tapping.targets))
    assert followable(tapping, drawn) == drawn
    assert all(dry_run(tapping, p.order).problem is None for p in drawn)


def test_a_fixed_study_order_the_task_cannot_follow_is_refused():
    with pytest.raises(UsageError, match="does not accomplish the task"):
        fixed_order(load(ROOT / "examples" / "tapping.hrc"), "1,2")
