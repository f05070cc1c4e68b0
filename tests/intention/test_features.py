import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.intention.features import (
    DIST_CLIP,
    DIST_SCALE,
    FEATURE_CLIP,
    normalise,
    pack_paths,
    sequence_snapshots,
    snapshots,
)

LINE = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]])


def test_push_along_path_is_angle_zero():
    h = snapshots([0.2, 0.0, 0.0], [10.0, 0.0, 0.0], [LINE])
    assert h.shape == (1, 3)
    assert h[0, 0] == pytest.approx(0.0, abs=1e-7)
    assert h[0, 1] == pytest.approx(0.0, abs=1e-12)
    assert h[0, 2] == pytest.approx(10.0)


def test_push_against_path_is_pi():
    h = snapshots([0.2, 0.0, 0.0], [-5.0, 0.0, 0.0], [LINE])
    assert h[0, 0] == pytest.approx(math.pi, abs=1e-7)


def test_lateral_push_is_right_angle_and_distance_to_closest_point():
    h = snapshots([0.3, 0.04, 0.0], [0.0, 3.0, 4.0], [LINE])
    assert h[0, 0] == pytest.approx(math.pi / 2)
    assert h[0, 1] == pytest.approx(0.04)
    assert h[0, 2] == pytest.approx(5.0)


def test_45_degrees_on_a_bent_path_uses_the_closest_segment_tangent():
    bent = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0]], dtype=float)
    h = snapshots([1.01, 0.6, 0.0], [1.0, 1.0, 0.0], [bent])  # closest to the second (+y) leg
    assert h[0, 0] == pytest.approx(math.pi / 4)
    assert h[0, 1] == pytest.approx(0.01)


def test_behind_the_start_uses_first_segment_and_distance_to_start():
    h = snapshots([-0.1, 0.0, 0.0], [-1.0, 0.0, 0.0], [LINE])
    assert h[0, 0] == pytest.approx(math.pi)
    assert h[0, 1] == pytest.approx(0.1)


def test_zero_force_and_nan_force_give_right_angle_and_zero_magnitude():
    for f in ([0.0, 0.0, 0.0], [np.nan, 1.0, 0.0], [np.inf, 0.0, 0.0]):
        h = snapshots([0.2, 0.0, 0.0], f, [LINE])
        assert np.all(np.isfinite(h))
        assert h[0, 0] == pytest.approx(math.pi / 2)
        assert h[0, 2] == 0.0


def test_nan_position_is_far_not_nan():
    h = snapshots([np.nan, 0.0, 0.0], [1.0, 0.0, 0.0], [LINE])
    assert np.all(np.isfinite(h))
    assert h[0, 1] == pytest.approx(DIST_CLIP * DIST_SCALE)


def test_single_point_path_uses_direction_to_the_point():
    h = snapshots([0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [np.array([[0.0, 0.5, 0.0]])])
    assert h[0, 0] == pytest.approx(0.0, abs=1e-7)
    assert h[0, 1] == pytest.approx(0.5)
    # on the point itself the direction is undefined -> pi/2
    h = snapshots([0.0, 0.5, 0.0], [0.0, 2.0, 0.0], [np.array([[0.0, 0.5, 0.0]] * 3)])
    assert h[0, 0] == pytest.approx(math.pi / 2)


def test_malformed_paths_raise_value_error():
    with pytest.raises(ValueError):
        pack_paths([np.zeros((0, 3))])
    with pytest.raises(ValueError):
        pack_paths([np.zeros((4, 2))])
    with pytest.raises(ValueError):
        pack_paths([np.array([[0, 0, 0], [np.nan, 0, 0]])])


def test_normalise_scales_and_clips():
    n = normalise([[math.pi, 0.05, 15.0], [0.0, 10.0, 1000.0]])
    assert n[0] == pytest.approx([1.0, 0.5, 0.5])
    assert n[1] == pytest.approx([0.0, FEATURE_CLIP, FEATURE_CLIP])


vec = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(x=vec, f=vec, pts=st.lists(vec, min_size=1, max_size=6), n_paths=st.integers(1, 4))
def test_vectorised_equals_one_at_a_time_and_in_range(x, f, pts, n_paths):
    paths = [np.asarray(pts, dtype=float) + 0.1 * k for k in range(n_paths)]
    both = snapshots(x, f, paths)
    for k, p in enumerate(paths):
        one = snapshots(x, f, [p])
        np.testing.assert_allclose(both[k], one[0], atol=1e-6)  # arccos near 0/π amplifies rounding
        seq = sequence_snapshots([x, x], [f, f], p)
        np.testing.assert_allclose(seq[1], one[0], atol=1e-6)
    assert np.all((both[:, 0] >= 0) & (both[:, 0] <= math.pi + 1e-12))
    assert np.all(both[:, 1] >= 0)
    # distance is to the closest point: never more than to any vertex
    for k, p in enumerate(paths):
        assert both[k, 1] <= np.min(np.linalg.norm(p - np.asarray(x), axis=1)) + 1e-9
