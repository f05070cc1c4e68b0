"""Pins the closed loop's numbers: a short seeded run must not change under refactoring.

The golden values were recorded before the loop's performance work (issue 4,
item 11) and the optimised loop reproduces them bit for bit on the machine
that recorded them. The tolerances only absorb floating-point noise between
BLAS builds/CPUs (a fused multiply-add in a 3-element dot product changes the
last bit): 1e-9 relative on the effort and on Eq. 4's d(i), and the trace's own
rounding (1e-6 m) on positions. Any behavioural change (a different winner,
tick, force law or limit) moves these by far more.
"""

import json
from pathlib import Path

import pytest

from hrcdsl.runner import RunConfig, run

# A frozen copy of examples/tapping.hrc as it was when the values were recorded (the
# example itself may evolve; this test pins the loop, not the example).
TAPPING = Path(__file__).resolve().parent / "data" / "tapping_pinned.hrc"

# Proactive, seed 0 (operator order 3, 5, 4, 1, 2), geometric intention, 3 s simulated.
GOLDEN_EFFORT = 0.5866733761401876  # N·s
GOLDEN_WINNERS = [
    (1, "tapping/tappingTask(3)/approach(3)"),
    (88, None),
    (170, "tapping/tappingTask(3)/executeTapping(3)"),
    (268, "tapping/tappingTask(2)/approach(2)"),
]
GOLDEN_EE = {  # tick index -> end-effector position (m), as traced (6 decimals)
    49: (0.542081, -2.9e-05, 0.32614),
    99: (0.51308, -7e-06, 0.239208),
    149: (0.506687, -2e-06, 0.220044),
    199: (0.501095, -0.0, 0.201707),
    249: (0.500018, -0.0, 0.186982),
    299: (0.504966, -0.005959, 0.197191),
}
GOLDEN_FORCE_LAST = (-0.8213, 1.3987, -0.9337)  # N, filtered human force at the last tick
GOLDEN_D_LAST = {  # Eq. 4's remaining path length d(i) at the last tick (m)
    "hole(1)": 0.2491397046283976,
    "hole(2)": 0.1498179990807764,
    "hole(3)": 0.010570168065019588,
    "hole(4)": 0.16410217836687502,
    "hole(5)": 0.2578805941053087,
}


@pytest.fixture(scope="module")
def pinned(tmp_path_factory):
    from hrcdsl.lang import load

    path = tmp_path_factory.mktemp("pin") / "trace.jsonl"
    res = run(load(TAPPING), RunConfig(mode="proactive", seed=0, intention="geometric",
                                       duration=3.0, trace=str(path)))
    recs = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]
    return res, recs


def test_short_seeded_run_matches_the_recorded_summary(pinned) -> None:
    res, recs = pinned
    assert res.ticks == len(recs) == 300
    assert res.order == ("hole(3)",)
    assert res.wrong_approaches == 1 and res.protective_stops == 0 and res.faults == 0
    assert res.effort == pytest.approx(GOLDEN_EFFORT, rel=1e-9, abs=0.0)


def test_short_seeded_run_matches_the_recorded_trace(pinned) -> None:
    _, recs = pinned
    changes = []
    prev: object = "start"
    for rec in recs:
        w = rec["winners"].get("arm")
        if w != prev:
            changes.append((rec["tick"], w))
            prev = w
    assert changes == GOLDEN_WINNERS
    for i, x in GOLDEN_EE.items():
        assert recs[i]["ee_position"] == pytest.approx(x, abs=1.01e-6), i
    assert recs[-1]["human_force"] == pytest.approx(GOLDEN_FORCE_LAST, abs=1.01e-4)
    d = {k: v["d"] for k, v in recs[-1]["robot"].items()}
    assert d == pytest.approx(GOLDEN_D_LAST, rel=1e-9)
