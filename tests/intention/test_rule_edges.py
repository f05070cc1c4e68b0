"""Edges of the Δ/λ rule that mutation testing found unpinned (issue 20, item 3)."""

import numpy as np
import pytest

from hrcdsl.intention.rule import (
    DEFAULT_DELTA,
    DEFAULT_LAMBDA,
    RuleBatch,
    classify_sequence,
)


def test_defaults_are_the_papers_and_work_without_arguments():
    assert (DEFAULT_DELTA, DEFAULT_LAMBDA) == (40, 0.5)
    y = np.full((40, 4), 0.1)
    y[:, 2] = 0.51  # just above the default λ for Δ = 40 steps
    assert classify_sequence(y) == (2, 39)
    b = RuleBatch()
    b.select([None])
    for _ in range(40):
        cur = b.update(y[:1])
    assert cur.tolist() == [2]


def test_scores_must_be_two_dimensional():
    with pytest.raises(ValueError, match="T, n_classes"):
        classify_sequence(np.full(50, 0.9), delta=3, lam=0.5)


def test_an_empty_batch_has_empty_rows_and_minus_one_means_nothing():
    b = RuleBatch(delta=2, lam=0.5)
    assert len(b) == 0 and b.current.shape == (0,) and b.first_step.shape == (0,)
    assert b.current_names() == []
    b.select([None, None])
    low = np.full((2, 4), 0.1)
    assert b.update(low).tolist() == [-1, -1]  # no class fires: exactly -1
    hi = low.copy()
    hi[:, 1] = 0.9
    b.update(hi)
    assert b.update(hi).tolist() == [1, 1]
    b.reset_rows(np.array([True, False]))
    assert b.current.tolist() == [-1, 1] and b.first.tolist() == [-1, 1]
    assert b.first_step.tolist() == [-1, 2]  # fired on the third update (step 2)
