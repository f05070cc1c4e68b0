import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.intention.rule import RuleBatch, RuleState, classify_batch, classify_sequence


def scores(seq_c1):
    """(T, 4) scores with class 1 taking the given values and the rest sharing the remainder."""
    v = np.asarray(seq_c1, dtype=float)
    rest = (1 - v) / 3
    return np.stack([rest, v, rest, rest], axis=1)


def test_fires_exactly_at_the_delta_th_consecutive_step():
    y = scores([0.2] * 10 + [0.9] * 50)
    assert classify_sequence(y, delta=40, lam=0.5) == (1, 10 + 40 - 1)


def test_one_step_short_never_fires():
    y = scores([0.9] * 39 + [0.1] + [0.9] * 39)
    assert classify_sequence(y, delta=40, lam=0.5) == (None, None)


def test_threshold_is_strict_and_below_lambda_never_fires():
    assert classify_sequence(scores([0.5] * 100), 40, 0.5) == (None, None)
    assert classify_sequence(scores([0.49] * 100), 40, 0.5) == (None, None)


def test_break_resets_the_count():
    y = scores([0.9] * 30 + [0.4] + [0.9] * 40)
    assert classify_sequence(y, 40, 0.5) == (1, 30 + 1 + 39)


def test_nan_scores_break_the_run():
    v = [0.9] * 20 + [np.nan] + [0.9] * 25
    assert classify_sequence(scores(v), 25, 0.5) == (1, 45)


def test_first_class_to_complete_wins():
    y = np.zeros((60, 4))
    y[:, 2] = 0.6  # class O above 0.5 from step 0
    y[10:, 2] = 0.2
    y[5:, 3] = 0.7  # class DO from step 5, completes at step 5 + 9
    assert classify_sequence(y, 10, 0.5) == (2, 9)


def test_online_state_current_and_first():
    r = RuleState(delta=3, lam=0.5)
    out = [r.update(s) for s in scores([0.9, 0.9, 0.9, 0.9, 0.1, 0.9])]
    assert out == [None, None, 1, 1, None, None]
    assert (r.first, r.first_step) == (1, 2)
    assert r.current_name is None
    r.reset()
    assert r.first is None and r.steps == 0


def test_bad_parameters_raise():
    with pytest.raises(ValueError):
        RuleState(delta=0)
    with pytest.raises(ValueError):
        classify_sequence(np.zeros((5, 4)), 3, 1.0)
    with pytest.raises(ValueError):
        RuleState(delta=3).update([0.1, 0.2])


@settings(max_examples=60, deadline=None)
@given(
    vals=st.lists(st.lists(st.floats(0, 1), min_size=4, max_size=4), min_size=1, max_size=60),
    delta=st.integers(1, 8),
    lam=st.sampled_from([0.3, 0.5, 0.7]),
)
def test_online_offline_and_batch_agree(vals, delta, lam):
    y = np.asarray(vals)
    offline = classify_sequence(y, delta, lam)
    r = RuleState(delta, lam)
    for row in y:
        r.update(row)
    assert (r.first, r.first_step) == offline
    cls, step = classify_batch(y[None], delta, lam)
    assert (None if cls[0] < 0 else int(cls[0]), None if step[0] < 0 else int(step[0])) == offline
    if offline[0] is not None:
        c, t = offline
        assert np.all(y[t - delta + 1 : t + 1, c] > lam)


@settings(max_examples=80, deadline=None)
@given(
    vals=st.lists(st.lists(st.sampled_from([0.0, 0.2, 0.45, 0.55, 0.8, 1.0, float("nan")]),
                           min_size=12, max_size=12), min_size=1, max_size=50),
    delta=st.integers(1, 6),
    lam=st.sampled_from([0.3, 0.5]),
    events=st.lists(st.tuples(st.integers(0, 49), st.sampled_from(["reset", "drop", "add"]),
                              st.integers(0, 2)), max_size=6),
)
def test_rule_batch_rows_behave_exactly_as_rule_states(vals, delta, lam, events):
    """Three sequences side by side, with restarts and candidates leaving and arriving."""
    y = np.asarray(vals).reshape(len(vals), 3, 4)
    batch = RuleBatch(delta, lam)
    batch.select([None, None, None])
    states = [RuleState(delta, lam) for _ in range(3)]
    for t in range(len(y)):
        for when, what, row in events:
            if when != t:
                continue
            if what == "reset":
                batch.reset_rows(np.arange(3) == row)
                states[row].reset()
            else:  # a candidate leaves and a new one takes its place, or rows are reordered
                order = [2, 0, 1] if what == "add" else [0, 1, 2]
                batch.select([None if (what == "drop" and i == row) else i for i in order])
                states = [RuleState(delta, lam) if (what == "drop" and i == row) else states[i]
                          for i in order]
        cur = batch.update(y[t])
        for i, r in enumerate(states):
            r.update(y[t, i])
            assert (None if cur[i] < 0 else int(cur[i])) == r.current
            assert (None if batch.first[i] < 0 else int(batch.first[i])) == r.first
            assert (None if batch.first_step[i] < 0 else int(batch.first_step[i])) == r.first_step
            assert batch.steps[i] == r.steps
    assert batch.current_names() == [r.current_name for r in states]


def test_rule_batch_refuses_a_wrong_shape():
    b = RuleBatch(3, 0.5)
    b.select([None, None])
    with pytest.raises(ValueError):
        b.update(np.zeros((3, 4)))
    with pytest.raises(ValueError):
        RuleBatch(0)
