"""Statistics: mean ± std, the Pratt-zero Wilcoxon test, pairing, per-mode summaries."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import wilcoxon

from hrcdsl.study.records import RunRecord
from hrcdsl.study.stats import MeanStd, paired_tests, summarize, wilcoxon_pratt


def rec(person, mode, effort, time=90.0, **kw):
    base = dict(person=person, mode=mode, seed=person, balance=0.5, intention="geometric",
                operator_order=("a", "b"), order=("a", "b"), accomplished=True, in_order=True,
                execution_time=time, effort=effort, wrong_approaches=0, protective_stops=0,
                faults=0, ticks=100, stiffness=300.0, damping=15.0, plan_time=3.0,
                reaction_delay=0.2, max_force=60.0, noise_std=0.5)
    return RunRecord(**(base | kw))


def test_mean_and_sample_std():
    m = MeanStd.of([1.0, 2.0, 3.0, 4.0])
    assert m.mean == 2.5 and m.n == 4
    assert m.std == pytest.approx(math.sqrt(5 / 3))  # ddof = 1
    assert m.format() == "2.50 ± 1.29"
    assert MeanStd.of([7.0]).std == 0.0
    empty = MeanStd.of([])
    assert empty.n == 0 and math.isnan(empty.mean) and empty.format() == "–"


def test_pratt_ranks_the_zero_then_drops_it():
    # d = a - b = [0.5, -0.2, 0, 0.3, 0.9, 0.1]; |d| ranked with the zero: 0→1, 0.1→2,
    # 0.2→3, 0.3→4, 0.5→5, 0.9→6; the zero's rank dropped: R- = 3, R+ = 17 → W = 3.
    # (Wilcoxon's own zero handling drops the zero first: R- = 2.)
    a = np.array([1.5, 1.8, 3.0, 4.3, 5.9, 6.1])
    b = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    w, p, zeros = wilcoxon_pratt(a, b)
    assert w == 3.0 and zeros == 1
    assert wilcoxon(a, b, zero_method="wilcox").statistic == 2.0
    assert p == pytest.approx(wilcoxon(a, b, zero_method="pratt").pvalue)
    assert 0.0 < p < 1.0


def test_degenerate_samples_do_not_reach_scipy():
    assert wilcoxon_pratt([1.0, 2.0], [1.0, 2.0]) == (0.0, 1.0, 2)
    w, p, z = wilcoxon_pratt([], [])
    assert math.isnan(w) and math.isnan(p) and z == 0
    with pytest.raises(ValueError):
        wilcoxon_pratt([1.0], [1.0, 2.0])


def test_a_clear_shift_is_significant_and_symmetric():
    rng = np.random.default_rng(0)
    base = rng.uniform(60, 120, 40)
    low = base * 0.5 + rng.normal(0, 2, 40)
    w1, p1, _ = wilcoxon_pratt(base, low)
    w2, p2, _ = wilcoxon_pratt(low, base)
    assert p1 < 1e-6 and p1 == pytest.approx(p2) and w1 == w2


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(-5, 5), st.integers(-5, 5)), min_size=1, max_size=25))
def test_p_value_is_a_probability_and_matches_scipy(pairs):
    a = [float(x) for x, _ in pairs]
    b = [float(y) for _, y in pairs]
    w, p, zeros = wilcoxon_pratt(a, b)
    assert 0.0 <= p <= 1.0
    assert zeros == sum(x == y for x, y in pairs)
    if zeros < len(pairs):
        with np.errstate(all="ignore"):
            ref = wilcoxon(a, b, zero_method="pratt")
        assert w == ref.statistic
        assert p == pytest.approx(ref.pvalue, nan_ok=True)


def test_paired_tests_pair_by_person_and_skip_crashed_runs():
    recs = []
    for i in range(8):
        recs.append(rec(i, "passive", 100.0 + i, time=95.0 + i))
        recs.append(rec(i, "proactive", 30.0 + i, time=95.0 + i))
    recs.append(rec(8, "passive", 1.0))  # nobody to pair with
    recs.append(rec(9, "passive", 50.0))
    recs.append(rec(9, "proactive", math.nan, error="RuntimeError: boom"))
    tests = {(t.metric, t.mode_a, t.mode_b): t
             for t in paired_tests(recs, ("passive", "proactive"))}
    eff = tests[("effort", "passive", "proactive")]
    assert eff.n == 8 and eff.zeros == 0 and eff.median_diff == 70.0
    assert eff.statistic == 0.0 and eff.p_value < 0.01
    tim = tests[("execution_time", "passive", "proactive")]
    assert tim.n == 8 and tim.zeros == 8 and tim.p_value == 1.0 and tim.median_diff == 0.0


def test_every_pair_of_modes_in_order():
    recs = [rec(i, m, 1.0 + i) for i in range(3) for m in ("passive", "guided", "proactive")]
    got = [(t.metric, t.mode_a, t.mode_b)
           for t in paired_tests(recs, ("passive", "guided", "proactive"))]
    assert got == [(m, a, b) for m in ("effort", "execution_time")
                   for a, b in (("passive", "guided"), ("passive", "proactive"),
                                ("guided", "proactive"))]


def test_summaries_count_runs_and_exclude_crashes_from_the_means():
    recs = [
        rec(0, "guided", 50.0, wrong_approaches=2, protective_stops=1),
        rec(1, "guided", 70.0, wrong_approaches=0, in_order=False, order=("b", "a")),
        rec(2, "guided", 60.0, accomplished=False, in_order=False, order=("a",), time=150.0),
        rec(3, "guided", math.nan, error="bad input: x"),
    ]
    (s,) = summarize(recs, ("guided",))
    assert (s.runs, s.crashed, s.accomplished, s.in_order) == (3, 1, 2, 1)
    assert s.effort.mean == 60.0 and s.effort.n == 3
    assert s.execution_time.mean == pytest.approx(110.0)
    assert s.wrong_total == 2 and s.protective_stops == 1
    assert s.wrong_approaches.mean == pytest.approx(2 / 3)
