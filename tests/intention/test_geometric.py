from dataclasses import dataclass, field

import numpy as np

from hrcdsl.intention.geometric import GeometricIntention, lookahead_point


@dataclass
class Obs:
    time: float
    ee_position: np.ndarray
    human_force: np.ndarray
    paths: dict = field(default_factory=dict)


X0 = np.array([0.5, 0.0, 0.3])
PATHS = {
    "a": np.array([X0, X0 + np.array([0.3, 0, 0])]),
    "b": np.array([X0, X0 + np.array([0, 0.3, 0])]),
    "c": np.array([X0, X0 + np.array([-0.3, 0, 0])]),
}


def run(force, steps=30):
    g = GeometricIntention()
    s = {}
    for k in range(steps):
        s = g.scores(Obs(0.01 * k, X0, np.asarray(force, float), PATHS), [*list(PATHS), "nopath"])
    return s


def test_force_towards_a_target_scores_it_highest():
    s = run([10.0, 1.0, 0.0])
    assert s["a"] > 0.9 and s["b"] < 0.2 and s["c"] == 0.0 and s["nopath"] == 0.0


def test_light_touch_and_nan_force_score_zero():
    assert all(v == 0.0 for v in run([1.0, 0, 0]).values())
    s = run([np.nan, 0, 0])
    assert all(np.isfinite(v) and v == 0.0 for v in s.values())


def test_scores_are_smoothed_in_time():
    g = GeometricIntention(tau=0.15)
    s1 = g.scores(Obs(0.0, X0, np.zeros(3), PATHS), ["a"])
    s2 = g.scores(Obs(0.01, X0, np.array([10.0, 0, 0]), PATHS), ["a"])
    assert s1["a"] == 0.0 and 0.0 < s2["a"] < 0.2


def test_lookahead_point_walks_along_the_path():
    p = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0]], dtype=float)
    np.testing.assert_allclose(lookahead_point(p, [0.05, 0.01, 0], 0.1), [0.1, 0.05, 0])
    np.testing.assert_allclose(lookahead_point(p, [0.0, 0.0, 0], 1.0), [0.1, 0.1, 0])


def test_malformed_path_scores_zero():
    g = GeometricIntention()
    s = g.scores(Obs(0.0, X0, np.array([10.0, 0, 0]), {"bad": np.zeros((0, 3))}), ["bad"])
    assert s == {"bad": 0.0}
