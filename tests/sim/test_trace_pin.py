"""Pins the closed loop's numbers: a short seeded run must not change under refactoring.

The golden values were first recorded before the loop's performance work
(issue 4, item 11), which reproduced them bit for bit; they were re-recorded
once, on purpose, when the simulated operator's hand plan started to begin
at the end effector's velocity instead of at rest (issue 6). The tolerances
only absorb floating-point noise between BLAS builds/CPUs (a fused
multiply-add in a 3-element dot product changes the last bit): 1e-9
relative on the effort, on Eq. 4's d(i) and on the activations μ, and the trace's own rounding
(1e-6 m) on positions. Any behavioural change (a different winner, tick,
force law or limit) moves these by far more.
"""

import json
from pathlib import Path

import pytest

from hrcdsl.runner import RunConfig, run

# A frozen copy of examples/tapping.hrc as it was when the values were recorded (the
# example itself may evolve; this test pins the loop, not the example).
TAPPING = Path(__file__).resolve().parent / "data" / "tapping_pinned.hrc"

# Proactive, seed 0 (operator order 3, 5, 4, 1, 2), geometric intention, 3 s simulated.
GOLDEN_EFFORT = 0.40364460502527555  # N·s
GOLDEN_WINNERS = [
    (1, "tapping/tappingTask(3)/approach(3)"),
    (88, None),
    (170, "tapping/tappingTask(3)/executeTapping(3)"),
    (268, "tapping/tappingTask(2)/approach(2)"),
]
GOLDEN_EE = {  # tick index -> end-effector position (m), as traced (6 decimals)
    49: (0.542038, -0.0, 0.326025),
    99: (0.51307, -0.0, 0.239182),
    149: (0.506683, -0.0, 0.220035),
    199: (0.501095, -0.0, 0.201702),
    249: (0.500018, -0.0, 0.186984),
    299: (0.505041, -0.006044, 0.197253),
}
GOLDEN_FORCE_LAST = (-0.2902, 0.6012, -0.7284)  # N, filtered human force at the last tick
GOLDEN_D_LAST = {  # Eq. 4's remaining path length d(i) at the last tick (m)
    "hole(1)": 0.24914024807807458,
    "hole(2)": 0.14976026906123263,
    "hole(3)": 0.010620886464372255,
    "hole(4)": 0.16422299255805323,
    "hole(5)": 0.25800142825448047,
}

# μ of Eqs. 1, 3-5 of approach(1..5) at sampled ticks (added in issue 20: the pin
# covered winners, effort, positions and d(i) but not the activation scale)
GOLDEN_MU = {
    49: (
        1.373568367579289,
        1.4159717655098232,
        1.4446452478979797,
        1.415971589190848,
        1.3735681473453831,
    ),
    149: (
        1.3590540820935288,
        1.4096837213728979,
        1.4911997051634782,
        1.4096835863665544,
        1.359053913461378,
    ),
    249: (
        1.3546825322166554,
        1.4092879710447415,
        1.4945767052915233,
        1.4092878445153318,
        1.354682376365408,
    ),
    299: (
        1.3961915633008022,
        1.4375998878911531,
        1.495574630639845,
        1.4315737531008113,
        1.3924994048939665,
    ),
}


@pytest.fixture(scope="module")
def pinned(tmp_path_factory):
    from hrcdsl.lang import load

    path = tmp_path_factory.mktemp("pin") / "trace.jsonl"
    res = run(load(TAPPING), RunConfig(mode="proactive", seed=0, intention="geometric",
                                       duration=3.0, trace=str(path)))
    lines = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]
    # trace v2: a header line first, then one record per tick (the pinned fields unchanged)
    assert lines[0]["format"] == "hrcdsl-trace" and lines[0]["version"] == 2
    return res, lines[1:]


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


def test_short_seeded_run_matches_the_recorded_activations(pinned) -> None:
    _, recs = pinned
    for i, mus in GOLDEN_MU.items():
        nodes = recs[i]["nodes"]
        got = tuple(nodes[f"tapping/tappingTask({j})/approach({j})"]["mu"] for j in range(1, 6))
        assert got == pytest.approx(mus, rel=1e-9), i
