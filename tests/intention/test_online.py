from dataclasses import dataclass, field

import numpy as np
import pytest
import torch
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hrcdsl.intention import ModelFileError, default_model_path, load_default_source
from hrcdsl.intention.features import pack_paths, snapshots
from hrcdsl.intention.models import FFNet, LstmNet, save_model
from hrcdsl.intention.online import LstmIntention, _from_here, batched_vs_single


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
    steps = src._rules["t0"].steps
    src.scores(Obs(0.012, X0, fs[2], PATHS), ["t0"])
    assert src._rules["t0"].steps == steps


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
    assert src.in_contact and src._rules["t0"].steps > 0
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
    got = _from_here(x, f, pack_paths(kept))
    want = snapshots(x, f, [np.array([x, e]) for e in ends])
    np.testing.assert_allclose(got, want, atol=1e-6)  # arccos near 0 amplifies rounding
    assert np.all(got[:, 1] == 0.0)  # the end effector is the path's start


def test_from_here_hand_built_cases():
    x = np.array([0.5, 0.0, 0.3])
    ends = pack_paths([np.array([[0.0, 0.0, 0.0], [0.8, 0.0, 0.3]]),
                       np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.3]]),
                       np.array([[0.0, 0.0, 0.0], [0.5, 0.0005, 0.3]])])
    h = _from_here(x, np.array([10.0, 0.0, 0.0]), ends)
    np.testing.assert_allclose(h[:, 0], [0.0, np.pi, np.pi / 2])  # towards, away, within 1 mm
    np.testing.assert_allclose(h[:, 1:], [[0.0, 10.0]] * 3)
    h = _from_here(x, np.array([np.nan, 0.0, 0.0]), ends)  # NaN force: no force
    np.testing.assert_allclose(h[:, 0], np.pi / 2)
    np.testing.assert_allclose(h[:, 2], 0.0)
    h = _from_here(np.full(3, np.nan), np.array([10.0, 0, 0]), ends)
    assert np.all(np.isfinite(h)) and np.all(h[:, 1] > 0.2)  # unknown position: "far"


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
                                    {"dc_weight": float("nan")}, {"reference": "there"}])
def test_bad_scoring_options_are_refused(kwargs):
    with pytest.raises(ValueError):
        LstmIntention(net(), **kwargs)
