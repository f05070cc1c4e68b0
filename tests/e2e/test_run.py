"""End-to-end headless runs of examples/tapping.hrc and the `hrcdsl run` command."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from hrcdsl.cli import main
from hrcdsl.errors import HrcError, UsageError
from hrcdsl.lang import load
from hrcdsl.runner import RunConfig, run
from hrcdsl.sim.operator import SimulatedOperator

ROOT = Path(__file__).resolve().parents[2]
TAPPING = ROOT / "examples" / "tapping.hrc"
ORDER = "1,3,5,2,4"
ORDER_KEYS = ("hole(1)", "hole(3)", "hole(5)", "hole(2)", "hole(4)")

torch.set_num_threads(1)  # the default intention source is the shipped LSTM


@pytest.fixture(scope="module")
def program():
    return load(TAPPING)


@pytest.fixture(scope="module")
def results(program):
    """The three modes with the default operator of seed 0 (order 3, 5, 4, 1, 2).

    No ``intention`` given: the default source, the shipped LSTM.
    """
    return {
        mode: run(program, RunConfig(mode=mode, seed=0, duration=120.0))
        for mode in ("passive", "guided", "proactive")
    }


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["passive", "guided", "proactive"])
def test_every_mode_taps_all_five_holes_in_the_operators_order(results, mode):
    r = results[mode]
    assert r.intention == "lstm"
    assert r.accomplished, r
    assert sorted(r.order) == [f"hole({i})" for i in range(1, 6)]
    assert r.order == r.operator_order
    assert r.protective_stops == 0 and r.faults == 0
    assert 5.0 < r.execution_time < 120.0
    assert r.effort > 0.0


@pytest.mark.slow
def test_an_order_the_robot_never_proposes_is_still_followed(program):
    """1,3,5,2,4 is never the nearest next hole: every proactive proposal is corrected."""
    r = run(program, RunConfig(mode="proactive", operator=ORDER, seed=0, duration=120.0))
    assert r.intention == "lstm"
    assert r.accomplished and r.order == ORDER_KEYS
    assert r.wrong_approaches >= 4


@pytest.fixture(scope="module")
def lstm_seeds(program, results):
    """Efforts (N·s) of the three modes with the default LSTM for operators of seeds 0-2."""
    out = {0: {m: r.effort for m, r in results.items()}}
    for seed in (1, 2):
        runs = {
            mode: run(program, RunConfig(mode=mode, seed=seed, duration=120.0))
            for mode in ("passive", "guided", "proactive")
        }
        assert all(r.accomplished and r.order == r.operator_order for r in runs.values())
        out[seed] = {m: r.effort for m, r in runs.items()}
    return out


@pytest.mark.slow
def test_assistance_lowers_the_operators_effort_with_the_lstm(lstm_seeds):
    """The default LSTM, operators of seeds 0, 1, 2 (each its own order).

    Measured (N·s, passive / guided / proactive): seed 0 40.9 / 25.6 / 26.7,
    seed 1 48.6 / 30.0 / 25.2, seed 2 41.6 / 33.4 / 20.9; mean 43.7 / 29.7 /
    24.3. Per operator both assisted modes cost at most 0.80x passive (asserted
    with a margin: 0.85x); guided vs proactive is NOT ordered per operator:
    seed 0 has proactive above guided (26.7 > 25.6), and so has seed 3 (25.7 >
    20.5) of seeds 3-4 measured beside them; the full order proactive < guided <
    passive holds for the mean over the three operators (by 5.4 N·s) and in the
    6-person studies (tests/study/test_reproduction.py, docs/study.md).
    """
    for seed, e in lstm_seeds.items():
        assert e["guided"] <= 0.85 * e["passive"], (seed, e)
        assert e["proactive"] <= 0.85 * e["passive"], (seed, e)
    mean = {m: sum(e[m] for e in lstm_seeds.values()) / len(lstm_seeds) for m in lstm_seeds[0]}
    assert mean["proactive"] < mean["guided"] < mean["passive"], mean
    assert mean["guided"] - mean["proactive"] >= 2.5, mean  # measured 5.4


@pytest.mark.slow
def test_assistance_lowers_the_operators_effort_geometric(program):
    """The full order proactive < guided < passive with the geometric source (seed 0)."""
    geo = {
        mode: run(program, RunConfig(mode=mode, seed=0, duration=120.0, intention="geometric"))
        for mode in ("passive", "guided", "proactive")
    }
    assert all(r.accomplished and r.order == r.operator_order for r in geo.values())
    e = {m: r.effort for m, r in geo.items()}
    assert e["proactive"] < e["guided"] < e["passive"], e


@pytest.mark.slow
def test_same_seed_same_trace(program, tmp_path):
    def traced(name, seed):
        path = tmp_path / name
        cfg = RunConfig(mode="proactive", operator="2,1,3,4,5", seed=seed, duration=8.0,
                        trace=str(path))
        res = run(program, cfg)
        return res, path.read_text(encoding="utf-8")

    r1, t1 = traced("a.jsonl", 4)
    r2, t2 = traced("b.jsonl", 4)
    _, t3 = traced("c.jsonl", 5)
    assert t1 == t2 and r1.effort == r2.effort
    assert t1 != t3  # other seed: other sensor and hand noise
    lines = t1.splitlines()
    assert len(lines) == r1.ticks + 1  # trace v2: the header line, then one line per tick
    assert json.loads(lines[0])["version"] == 2
    rec = json.loads(lines[-1])
    assert len(rec["ee_position"]) == 3 and len(rec["human_force"]) == 3
    assert all(math.isfinite(v) for v in rec["ee_position"])


class NanOperator(SimulatedOperator):
    """A person whose force reading turns to NaN for a while (a failed sensor)."""

    def force(self, t, x, v, robot_tapping=False, robot_goal=None):
        f = super().force(t, x, v, robot_tapping, robot_goal)
        return np.full(3, np.nan) if 1.0 <= t < 1.5 else f


def test_nan_operator_force_is_held_as_a_fault_and_the_run_goes_on(program):
    targets = {k: t.position for k, t in program.targets.items()}
    op = NanOperator(targets, ["hole(2)"], seed=0)
    r = run(program, RunConfig(mode="proactive", operator="2,1,3,4,5", seed=0,
                               intention="geometric",
                               duration=3.0), operator=op)
    assert r.faults >= 1
    assert any("fault" in e for e in r.events)
    assert math.isfinite(r.effort)


class ShoveOperator(SimulatedOperator):
    """A person who shoves with 70 N for 0.3 s, then lets go."""

    def force(self, t, x, v, robot_tapping=False, robot_goal=None):
        return np.array([0.0, 70.0, 0.0]) if 0.5 <= t < 0.8 else np.zeros(3)


def test_a_shove_trips_a_protective_stop_that_clears_after_the_hand_lets_go(program):
    targets = {k: t.position for k, t in program.targets.items()}
    op = ShoveOperator(targets, ["hole(2)"], seed=0)
    r = run(program, RunConfig(mode="proactive", operator="2,1,3,4,5", seed=0,
                               intention="geometric",
                               duration=2.5), operator=op)
    assert r.protective_stops == 1
    kinds = [e.split()[2].rstrip(":") for e in r.events]
    assert "protective_stop" in kinds and "reset" in kinds
    assert kinds.index("protective_stop") < kinds.index("reset")
    times = [float(e.split()[0][2:]) for e in r.events]
    stop_t = times[kinds.index("protective_stop")]
    reset_t = times[kinds.index("reset")]
    assert stop_t == pytest.approx(0.572, abs=0.005)  # 100 ms mean > 50 N: 70 N for 72 ms
    assert reset_t - 0.8 == pytest.approx(1.0, abs=0.1)  # 1 s below 2 N clears it


def test_duration_must_be_positive():
    with pytest.raises(UsageError, match="duration"):
        RunConfig(duration=0.0)
    with pytest.raises(UsageError, match="duration"):
        RunConfig(duration=-3.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"balance": 1.5}, "balance"), ({"mode": "lazy"}, "mode"),
     ({"control_rate": 1000.0, "executive_rate": 300.0}, "multiple"),
     ({"intention": "psychic"}, "intention")],
)
def test_bad_run_config_is_a_usage_error(kwargs, match):
    with pytest.raises(UsageError, match=match):
        RunConfig(**kwargs)


def test_cli_gui_without_display_exits_2(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    rc, _, err = _cli(str(TAPPING), "--gui", "--duration", "1", capsys=capsys)
    assert rc == 2 and "DISPLAY" in err


def test_unknown_robot_is_a_clear_error(program):
    with pytest.raises(HrcError, match="unknown robot"):
        run(program, RunConfig(robot="r2d2", duration=1.0))


def test_bad_operator_order_is_a_clear_error(program):
    with pytest.raises(HrcError, match="out of range"):
        run(program, RunConfig(operator="1,9", duration=1.0))


def _cli(*args, capsys):
    rc = main(["run", *args])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_bad_inputs_exit_2(tmp_path, capsys):
    rc, _, err = _cli(str(tmp_path / "missing.hrc"), capsys=capsys)
    assert rc == 2 and "missing.hrc" in err
    rc, _, err = _cli(str(TAPPING), "--robot", "r2d2", capsys=capsys)
    assert rc == 2 and "unknown robot" in err
    rc, _, err = _cli(str(TAPPING), "--duration", "0", capsys=capsys)
    assert rc == 2 and "duration" in err
    bad = tmp_path / "bad.hrc"
    bad.write_text("schema(s, [(b, true)], nope).\nbehavior b monitor\n", encoding="utf-8")
    rc, _, err = _cli(str(bad), capsys=capsys)
    assert rc == 2
    assert "bad.hrc:1:" in err  # the checker's diagnostics, file:line:col


def test_cli_not_accomplished_within_duration_exits_1(capsys):
    rc, out, _ = _cli(str(TAPPING), "--duration", "1", "--intention", "geometric", "--quiet",
                      capsys=capsys)
    assert rc == 1
    assert "NOT accomplished" in out and "operator effort" in out
    assert "intention: geometric" in out


@pytest.mark.slow
def test_cli_main_command_runs_headless_and_prints_the_summary(tmp_path):
    trace = tmp_path / "t.jsonl"
    out = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", "run", str(TAPPING), "--operator", ORDER,
         "--trace", str(trace)],
        capture_output=True, text=True, check=False, cwd=ROOT,
    )
    assert out.returncode == 0, out.stderr
    assert "task accomplished" in out.stdout
    assert "intention: lstm" in out.stdout  # the default source
    assert "hole(1), hole(3), hole(5), hole(2), hole(4)" in out.stdout
    assert "operator effort" in out.stdout and "protective stops" in out.stdout
    assert trace.read_text(encoding="utf-8").count("\n") > 100


def test_runner_and_run_command_import_light():
    code = (
        "import sys, hrcdsl.runner, hrcdsl.commands.run, hrcdsl.sim, hrcdsl.sim.operator;"
        "print(','.join(m for m in ('pybullet', 'torch', 'pinocchio') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_balance_presets_match_the_executive():
    from hrcdsl.commands.run import PRESETS, _balance
    from hrcdsl.executive import PRESETS as EXEC_PRESETS

    assert dict(EXEC_PRESETS) == PRESETS
    assert _balance("human-guided") == 0.75 and _balance("0.3") == 0.3


def test_default_intention_is_the_shipped_lstm(capsys):
    from hrcdsl.intention.online import LstmIntention
    from hrcdsl.runner import make_intention

    src, name = make_intention(None)
    assert name == "lstm" and isinstance(src, LstmIntention)
    assert make_intention("lstm")[1] == "lstm"
    assert make_intention("geometric")[1] == "geometric"
    assert make_intention("none") == (None, "none")
    rc, out, _ = _cli(str(TAPPING), "--duration", "1", "--quiet", capsys=capsys)
    assert rc == 1 and "intention: lstm" in out  # the summary names the source that ran
