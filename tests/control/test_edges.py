"""Edges of the admittance and shared-control laws that mutation testing found unpinned."""

import numpy as np
import pytest

from hrcdsl.control.admittance import Admittance
from hrcdsl.control.errors import ControlConfigError
from hrcdsl.control.shared import SharedController
from hrcdsl.control.trajectory import MinJerkPath


def test_admittance_stability_bound_is_dt_sqrt_k_over_m_below_2():
    # dt·√(K/M) = 1e-3·√(2.25e6/1) = 1.5 < 2: accepted, and stable
    a = Admittance(1.0, 0.0, 2.25e6, 1e-3, (0, 0, 0))
    a.reset((1e-3, 0, 0))
    for _ in range(200):
        a.step(np.zeros(3))
    assert np.all(np.abs(a.x) < 2e-3)
    with pytest.raises(ControlConfigError, match="unstable"):
        Admittance(1.0, 0.0, 4.0e6, 1e-3, (0, 0, 0))  # dt·√(K/M) = 2


def test_shared_gains_zero_allowed_negative_refused():
    SharedController(0.0, 0.0)
    for kp, kd in ((-0.5, 1.0), (1.0, -0.5)):
        with pytest.raises(ControlConfigError, match=">= 0"):
            SharedController(kp, kd)


def test_shared_controller_idle_force_and_done_after_the_duration():
    sc = SharedController(100.0, 10.0)
    f = sc.force(0.0, np.zeros(3), np.zeros(3))
    assert f.shape == (3,) and not f.any()
    path = MinJerkPath(np.zeros(3), np.array([0.2, 0.0, 0.0]))
    sc.start(path, 1.0)
    assert not sc.done(1.0 + 0.5 * path.duration)
    assert sc.done(1.0 + path.duration) and sc.done(1.0 + path.duration + 0.123)
