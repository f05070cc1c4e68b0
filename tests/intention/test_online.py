from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hrcdsl.intention import ModelFileError, default_model_path, load_default_source
from hrcdsl.intention.features import FEATURE_SCALES, pack_paths, snapshots
from hrcdsl.intention.models import FFNet, LstmNet, save_model
from hrcdsl.intention.online import LstmIntention, _from_here, batched_vs_single, path_ends


@dataclass
class Obs:
    time: float
    ee_position: np.ndarray
    human_force: np.ndarray
    paths: dict = field(default_factory=dict)


X0 = np.array([0.5, 0.0, 0.3])
PATHS = {
    f"t{k}": np.array([X0, X0 + 0.3 * np.array([np.cos(a), np.sin(a), 0.0])])
    for k, a in enumerate(np.linspace(0, np.pi, 5))
}


def net():
    torch.manual_seed(3)
    return LstmNet(8)


def forces(n, seed=0):
    rng = np.random.default_rng(seed)
    return [np.array([8.0, 2.0, 0.0]) + rng.normal(0, 1.0, 3) for _ in range(n)]


def test_batched_cell_equals_one_lstm_per_target():
    x = np.random.default_rng(0).random((30, 5, 3))
    batched, single = batched_vs_single(net(), x)
    np.testing.assert_allclose(batched, single, atol=1e-5)


def test_batched_scores_equal_one_source_per_target():
    m = net()
    together = LstmIntention(m)
    alone = {k: LstmIntention(m) for k in PATHS}
    for i, f in enumerate(forces(40)):
        obs = Obs(0.01 * i, X0 + 0.001 * i, f, PATHS)
        s_all = together.scores(obs, list(PATHS))
        for k, src in alone.items():
            s_one = src.scores(obs, [k])
            assert s_all[k] == pytest.approx(s_one[k], abs=1e-5)
    assert set(together.classes()) == set(PATHS)
    assert all(0.0 <= v <= 1.0 for v in s_all.values())


def test_candidates_appear_and_disappear():
    src = LstmIntention(net())
    fs = forces(20)
    for i in range(10):
        src.scores(Obs(0.01 * i, X0, fs[i], PATHS), ["t0", "t1"])
    assert set(src.classes()) == {"t0", "t1"}
    ref = LstmIntention(net())
    for i in range(10):
        ref.scores(Obs(0.01 * i, X0, fs[i], PATHS), ["t1"])
    for i in range(10, 20):
        s = src.scores(Obs(0.01 * i, X0, fs[i], PATHS), ["t1", "t2"])
        r = ref.scores(Obs(0.01 * i, X0, fs[i], PATHS), ["t1"])
        assert s["t1"] == pytest.approx(r["t1"], abs=1e-6)  # t1 kept its state
    assert set(src.classes()) == {"t1", "t2"}


def test_no_contact_scores_zero_and_nan_force_is_safe():
    src = LstmIntention(net())
    s = src.scores(Obs(0.0, X0, np.zeros(3), PATHS), list(PATHS))
    assert s == {k: 0.0 for k in PATHS}
    for i, f in enumerate(forces(10)):
        src.scores(Obs(0.01 * (i + 1), X0, f, PATHS), list(PATHS))
    assert src.in_contact
    s = src.scores(Obs(0.2, X0, np.array([np.nan, 1.0, 0.0]), PATHS), [*list(PATHS), "nopath"])
    assert all(np.isfinite(v) for v in s.values())
    assert s["nopath"] == 0.0
    bad = dict(PATHS, t0=np.array([[np.nan, 0, 0], [1, 1, 1]]))
    s = src.scores(Obs(0.21, X0, np.array([9.0, 0, 0]), bad), list(bad))
    assert s["t0"] == 0.0 and all(np.isfinite(v) for v in s.values())


def test_calls_faster_than_100hz_do_not_step():
    src = LstmIntention(net())
    fs = forces(3)
    src.scores(Obs(0.0, X0, fs[0], PATHS), ["t0"])
    src.scores(Obs(0.01, X0, fs[1], PATHS), ["t0"])
    steps = src.steps()["t0"]
    assert steps == 1  # the gate opened on the second call
    src.scores(Obs(0.012, X0, fs[2], PATHS), ["t0"])
    assert src.steps()["t0"] == steps


def test_from_file_refuses_ff_and_corrupt(tmp_path):
    p = tmp_path / "ff.pt"
    save_model(FFNet(), p)
    with pytest.raises(ModelFileError, match="FF"):
        LstmIntention.from_file(p)
    p.write_bytes(b"junk")
    with pytest.raises(ModelFileError):
        LstmIntention.from_file(p)


def test_shipped_default_model_loads_and_scores():
    src = load_default_source()
    assert default_model_path().endswith("lstm.pt")
    s = {}
    for i in range(60):
        s = src.scores(Obs(0.01 * i, X0, np.array([10.0, 0.0, 0.0]), PATHS), list(PATHS))
    # pushing along t0's path (+x): t0 is the operator's target, t4 (-x) is not
    assert s["t0"] > 0.5 > s["t4"]


def test_time_going_backwards_resets():
    src = LstmIntention(net())
    for i, f in enumerate(forces(10)):
        src.scores(Obs(1.0 + 0.01 * i, X0, f, PATHS), ["t0"])
    assert src.in_contact and src.steps()["t0"] > 0
    s = src.scores(Obs(0.0, X0, forces(1)[0], PATHS), ["t0"])
    assert s == {"t0": 0.0} and not src.in_contact  # a fresh run: gate closed again


# --- the closed-loop scoring: reference trajectory "from here" and w_DC ------------------

coords = arrays(np.float64, 3, elements=st.floats(-1.0, 1.0))


@settings(max_examples=60, deadline=None)
@given(x=coords, f=arrays(np.float64, 3, elements=st.floats(-30.0, 30.0)),
       ends=st.lists(coords, min_size=1, max_size=4))
def test_from_here_is_the_snapshot_against_the_straight_path_from_the_end_effector(x, f, ends):
    assume(all(np.linalg.norm(e - x) >= 1e-3 for e in ends))  # closer: π/2 (hand-built case)
    kept = [np.array([e + 0.2, 0.5 * (e + x), e]) for e in ends]  # arbitrary paths ending at e
    got, unit = _from_here(x, f, path_ends(pack_paths(kept)))
    want = snapshots(x, f, [np.array([x, e]) for e in ends])
    np.testing.assert_allclose(got, want, atol=1e-6)  # arccos near 0 amplifies rounding
    assert np.all(got[:, 1] == 0.0)  # the end effector is the path's start
    want_u = [(e - x) / np.linalg.norm(e - x) for e in ends]
    np.testing.assert_allclose(unit, want_u, atol=1e-12)


def test_from_here_hand_built_cases():
    x = np.array([0.5, 0.0, 0.3])
    ends = path_ends(pack_paths([np.array([[0.0, 0.0, 0.0], [0.8, 0.0, 0.3]]),
                                 np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.3]]),
                                 np.array([[0.0, 0.0, 0.0], [0.5, 0.0005, 0.3]])]))
    h, u = _from_here(x, np.array([10.0, 0.0, 0.0]), ends)
    np.testing.assert_allclose(h[:, 0], [0.0, np.pi, np.pi / 2])  # towards, away, within 1 mm
    np.testing.assert_allclose(u, [[1, 0, 0], [-1, 0, 0], [0, 0, 0]])  # no direction within 1 mm
    np.testing.assert_allclose(h[:, 1:], [[0.0, 10.0]] * 3)
    h, _ = _from_here(x, np.array([np.nan, 0.0, 0.0]), ends)  # NaN force: no force
    np.testing.assert_allclose(h[:, 0], np.pi / 2)
    np.testing.assert_allclose(h[:, 2], 0.0)
    h, u = _from_here(np.full(3, np.nan), np.array([10.0, 0, 0]), ends)
    assert np.all(np.isfinite(h)) and np.all(h[:, 1] > 0.2)  # unknown position: "far"
    assert np.all(u == 0.0)


def test_from_here_scores_ignore_where_the_kept_path_went():
    """Only the target (the path's end) matters, not the stale path the robot left."""
    end = np.add(X0, (0.3, 0.0, 0.0))
    straight = {"t": np.array([X0, end])}
    bent = {"t": np.array([np.add(X0, (0.0, 0.2, 0.0)), np.add(X0, (0.1, 0.2, 0.0)), end])}
    here = [LstmIntention(net()), LstmIntention(net())]
    kept = [LstmIntention(net(), reference="planned"), LstmIntention(net(), reference="planned")]
    for i, f in enumerate(forces(30)):
        o1, o2 = Obs(0.01 * i, X0, f, straight), Obs(0.01 * i, X0, f, bent)
        a, b = here[0].scores(o1, ["t"]), here[1].scores(o2, ["t"])
        assert a["t"] == pytest.approx(b["t"], abs=1e-6)
        c, d = kept[0].scores(o1, ["t"]), kept[1].scores(o2, ["t"])
    assert c["t"] != pytest.approx(d["t"], abs=1e-4)  # the planned reference does see it
    assert here[0].reference == "from_here" and load_default_source().reference == "from_here"


@pytest.mark.parametrize("w", [0.0, 0.5, 1.0])
def test_score_is_p_c_plus_w_dc_times_p_dc(w):
    src = LstmIntention(net(), dc_weight=w)
    for i, f in enumerate(forces(20)):
        s = src.scores(Obs(0.01 * i, X0, f, PATHS), list(PATHS))
    for k, p in src.probabilities().items():
        assert s[k] == pytest.approx(p[0] + w * p[1], abs=1e-9)


@pytest.mark.parametrize("kwargs", [{"dc_weight": 1.5}, {"dc_weight": -0.1},
                                    {"dc_weight": float("nan")}, {"reference": "there"},
                                    {"restart_angle": 0.0}, {"restart_angle": 4.0},
                                    {"restart_angle": float("nan")}])
def test_bad_scoring_options_are_refused(kwargs):
    with pytest.raises(ValueError):
        LstmIntention(net(), **kwargs)


# --- restart on a new reference direction ----------------------------------------------

GOAL = np.add(X0, (0.1, 0.0, 0.0))


def passing_run(src, n=40, force=(10.0, 0.0, 0.0)):
    """The end effector moves along +x through GOAL (0.1 m ahead), pushed along +x."""
    probs = []
    for i in range(n):
        x = np.add(X0, (0.005 * i + 0.0025, 0.0, 0.0))
        src.scores(Obs(0.01 * i, x, np.array(force), {"g": np.array([X0, GOAL])}), ["g"])
        probs.append(src.probabilities()["g"] if src.in_contact else None)
    return probs


def test_a_push_past_the_target_restarts_its_sequence_exactly_as_a_fresh_state():
    m = net()
    probs = passing_run(LstmIntention(m))
    first_past = 20  # x = 0.1025 m: the direction to GOAL turned from +x to -x
    # independent recomputation: the network run from a zero state over the
    # snapshots seen since the restart (angle π, d_h 0, 10 N), normalised
    h = np.array([np.pi, 0.0, 10.0]) / np.array(FEATURE_SCALES)
    seq = torch.from_numpy(np.tile(h, (40 - first_past, 1))[None].astype(np.float32))
    with torch.inference_mode():
        want = m.probabilities(seq)[0].numpy()
    got = np.array(probs[first_past:])
    np.testing.assert_allclose(got, want, atol=1e-5)
    latched = passing_run(LstmIntention(m, restart_angle=np.pi))  # π: never restarts
    assert not np.allclose(np.array(latched[first_past:]), want, atol=1e-3)


RECORDED = Path(__file__).resolve().parent / "data" / "push_past_hole3.csv"
HOLES = {f"hole({i})": np.array(p) for i, p in enumerate(
    [(0.5, -0.25, 0.2), (0.6, -0.12, 0.2), (0.5, 0.0, 0.2), (0.6, 0.12, 0.2), (0.5, 0.25, 0.2)], 1)}


def replay_recorded(src):
    """s_h of hole 3 and hole 1 over a recorded closed-loop push from hole 5 to hole 1."""
    rows = np.loadtxt(RECORDED, delimiter=",")
    paths = {k: np.array([rows[0, 1:4], v]) for k, v in HOLES.items()}
    out = []
    for r in rows:
        s = src.scores(Obs(r[0], r[1:4], r[4:7], paths), list(HOLES))
        out.append((r[0], s["hole(3)"], s["hole(1)"]))
    return np.array(out)


def test_the_shipped_network_stops_scoring_a_target_the_push_went_past():
    """Recorded before the restart existed: the person pushes from hole 5 through hole 3
    (y = 0, passed at t ≈ 6.4 s) to hole 1 (y = -0.25 m), 20-27 N against a robot that
    heads back to hole 3. The state latched on hole 3 (s_h ≈ 0.97 for 4 s, the robot
    kept pulling back: 100 N·s of effort); with the restart hole 3 drops at once."""
    t, s3, s1 = replay_recorded(load_default_source()).T
    past = t >= 6.7
    assert np.all(s3[past] < 0.05) and np.all(s1[past] > 0.9)
    assert np.any(s3[(t > 5.7) & (t < 6.3)] > 0.9)  # before passing it, hole 3 was in the way
    t, s3, _ = replay_recorded(load_default_source(restart_angle=np.pi)).T
    assert np.all(s3[(t >= 6.7) & (t <= 9.5)] > 0.5)  # what the restart fixes


# --- the verdict of the last contact is held while the hand is off -------------------------


def contact_then_release(src, candidates, n_on=30, n_off=60):
    out = []
    for i in range(n_on + n_off):
        f = np.array([8.0, 2.0, 0.0]) if i < n_on else np.zeros(3)
        s = src.scores(Obs(0.01 * i, X0, f, PATHS), candidates)
        out.append((src.in_contact, s))  # the gate after the call, its scores
    return out


def test_scores_of_the_last_step_with_the_hand_on_are_held_after_release():
    src = LstmIntention(net())
    seq = contact_then_release(src, list(PATHS))
    # the last step with the hand on (8 N); the gate closes a few steps later
    verdict = seq[29][1]
    assert seq[30][0]  # still "in contact" after the first step without force
    assert any(v > 0 for v in verdict.values())
    assert not src.in_contact
    assert seq[-1][1] == verdict  # held, 0.5 s after release
    # the next contact is fresh evidence: the held verdict is gone, and the scores are
    # those of a source that never holds anything (both reset their states at release)
    plain = LstmIntention(net(), hold=False)
    contact_then_release(plain, list(PATHS))
    for i in range(5):
        obs = Obs(5.0 + 0.01 * i, X0, np.array([8.0, 2.0, 0.0]), PATHS)
        assert src.scores(obs, list(PATHS)) == plain.scores(obs, list(PATHS))
    assert src.in_contact


def test_the_held_verdict_ends_when_one_of_its_targets_leaves_the_candidates():
    src = LstmIntention(net())
    seq = contact_then_release(src, list(PATHS))
    assert any(v > 0 for v in seq[-1][1].values())
    rest = [k for k in PATHS if k != "t0"]
    s = src.scores(Obs(1.0, X0, np.zeros(3), PATHS), rest)  # t0 was reached/accomplished
    assert s == {k: 0.0 for k in rest}
    s = src.scores(Obs(1.01, X0, np.zeros(3), PATHS), list(PATHS))
    assert s == {k: 0.0 for k in PATHS}  # and it does not come back


def test_without_hold_release_scores_zero():
    src = LstmIntention(net(), hold=False)
    seq = contact_then_release(src, list(PATHS))
    assert any(v > 0 for _, s in seq[:30] for v in s.values())
    assert seq[-1][1] == {k: 0.0 for k in PATHS}
