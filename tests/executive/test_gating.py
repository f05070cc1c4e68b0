"""``gating.drive_candidate`` directly: the moving winner with the highest μ, ties by resource."""

from __future__ import annotations

import numpy as np

from hrcdsl.executive.gating import drive_candidate
from hrcdsl.ltm import Primitive

R, M = Primitive.REACH, Primitive.MONITOR


def test_the_highest_mu_moving_winner_drives_whatever_the_resource_order():
    mu = np.array([0.9, 0.5])
    assert drive_candidate({"a": 0, "b": 1}, ["a", "b"], [R, R], mu) == 0
    assert drive_candidate({"a": 1, "b": 0}, ["a", "b"], [R, R], mu) == 0


def test_equal_mu_goes_to_the_resource_declared_first():
    mu = np.array([0.4, 0.4])
    assert drive_candidate({"a": 1, "b": 0}, ["a", "b"], [R, R], mu) == 1


def test_no_moving_winner_gives_minus_one():
    mu = np.array([0.7, 0.2])
    assert drive_candidate({"a": 0, "b": 1}, ["a", "b"], [M, M], mu) == -1
    assert drive_candidate({"a": 0}, ["a"], [M, R], mu) == -1
    assert drive_candidate({}, ["a"], [R], mu) == -1


def test_zero_and_negative_mu_still_drive():
    mu = np.array([0.0, -0.5])
    assert drive_candidate({"a": 0, "b": 1}, ["a", "b"], [R, R], mu) == 0
    assert drive_candidate({"a": 1, "b": 0}, ["a", "b"], [R, R], np.array([-0.5, -0.2])) == 1


def test_a_resource_without_a_winner_is_skipped():
    # the last behavior (index -1) moves and has the highest μ, but wins nothing
    mu = np.array([0.5, 0.1, 0.9])
    got = drive_candidate({"r1": 0, "r2": 1}, ["r0", "r1", "r2"], [R, M, R], mu)
    assert got == 0
