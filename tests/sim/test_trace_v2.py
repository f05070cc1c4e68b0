"""Trace v2 as `hrcdsl run --trace` writes it: what it records, and `hrcdsl audit` on it.

Real pybullet runs of the tapping example; the violations are injected into
the recorded records afterwards.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from hrcdsl.audit import audit, read_limits, read_trace
from hrcdsl.cli import main
from hrcdsl.lang import load
from hrcdsl.runner import RunConfig, quaternion, run
from hrcdsl.sim.operator import SimulatedOperator

ROOT = Path(__file__).resolve().parents[2]
TAPPING = ROOT / "examples" / "tapping.hrc"
LIM = read_limits("iiwa")


class PushOperator(SimulatedOperator):
    """A person who pushes 80 N sideways from 0.5 s on and never lets go."""

    def force(self, t, x, v, robot_tapping=False, robot_goal=None):
        return np.array([0.0, 80.0, 0.0]) if t >= 0.5 else np.zeros(3)


@pytest.fixture(scope="module")
def normal(tmp_path_factory):
    path = tmp_path_factory.mktemp("v2") / "run.jsonl"
    res = run(load(TAPPING), RunConfig(mode="proactive", seed=0, intention="geometric",
                                       duration=4.0, trace=str(path)))
    return res, path


@pytest.fixture(scope="module")
def pushed(tmp_path_factory):
    program = load(TAPPING)
    path = tmp_path_factory.mktemp("v2") / "push.jsonl"
    op = PushOperator({k: t.position for k, t in program.targets.items()}, ["hole(2)"], seed=0)
    res = run(program, RunConfig(mode="proactive", operator="2,1,3,4,5", seed=0,
                                 intention="geometric", duration=1.5, trace=str(path)),
              operator=op)
    return res, path


def test_the_header_names_the_format_robot_limits_and_program(normal):
    res, path = normal
    header, recs = read_trace(path)
    assert header["format"] == "hrcdsl-trace" and header["version"] == 2
    assert header["robot"] == "iiwa" and len(recs) == res.ticks
    files = [Path(f) for f in header["program_files"]]
    digest = hashlib.sha256(b"".join(f.read_bytes() + b"\0" for f in files)).hexdigest()
    assert header["program_sha256"] == digest
    assert header["limits"]["cartesian_speed_limit"] == LIM.speed
    assert header["limits"]["dq_max"] == pytest.approx(list(LIM.dq_max))
    root = header["root"]
    assert header["structure"][root]["parent"] is None
    beh = [s["behavior"] for s in header["structure"].values() if s["behavior"]]
    assert {b["target"] for b in beh} >= {f"hole({i})" for i in range(1, 6)}


def test_every_tick_has_the_joint_state_command_pose_wrench_and_events(normal):
    _, path = normal
    _, recs = read_trace(path)
    nq = len(LIM.q_min)
    for rec in recs:
        assert len(rec["q"]) == len(rec["qd"]) == len(rec["q_cmd"]) == len(rec["qd_cmd"]) == nq
        assert len(rec["ee_pose"]) == 7 and len(rec["wrench_raw"]) == 6
        assert rec["t"] == rec["time"] and isinstance(rec["events"], list)
        assert np.linalg.norm(rec["ee_pose"][3:]) == pytest.approx(1.0, abs=1e-5)
        assert rec["ee_pose"][:3] == rec["ee_position"]
    kinds = [e["kind"] for rec in recs for e in rec["events"]]
    assert "accomplished" in kinds  # hole(3) is tapped within 4 s
    acc = next(e for rec in recs for e in rec["events"] if e["kind"] == "accomplished")
    assert "hole(3)" in acc["cause"]


def test_quaternion_of_known_rotations():
    assert quaternion(np.eye(3)) == pytest.approx((0, 0, 0, 1))
    flip = np.diag([1.0, -1.0, -1.0])  # 180° about x: the iiwa's tool-down orientation
    assert np.abs(quaternion(flip)) == pytest.approx((1, 0, 0, 0))
    c, s = np.cos(0.3), np.sin(0.3)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    assert quaternion(rz) == pytest.approx((0, 0, np.sin(0.15), np.cos(0.15)))


def test_a_latched_stop_records_the_raw_force_not_zero(pushed):
    res, path = pushed
    assert res.protective_stops == 1
    _, recs = read_trace(path)
    stop = next(i for i, r in enumerate(recs)
                if any(e["kind"] == "protective_stop" for e in r["events"]))
    cause = next(e["cause"] for e in recs[stop]["events"] if e["kind"] == "protective_stop")
    assert "N" in cause
    later = recs[stop + 5:]
    assert later and all(r["stopped"] for r in later)
    for r in later:  # 80 N applied, the stop latched: the record says 80 N, not 0
        assert np.linalg.norm(r["human_force"]) == pytest.approx(80.0, abs=2.0)
        assert np.linalg.norm(r["wrench_raw"][:3]) == pytest.approx(80.0, abs=2.0)


def test_recorded_runs_audit_clean_and_injected_violations_are_found(normal, pushed):
    _, path = normal
    assert main(["audit", str(path)]) == 0
    _, recs = read_trace(path)
    bad = copy.deepcopy(recs)
    bad[50]["q"][1] = LIM.q_max[1] + 0.05
    bad[90]["ee_pose"][2] = LIM.box_min[2] - 0.03
    bad[130]["qd_cmd"][0] = 0.0  # not audited: the command's speed is audited from q_cmd
    bad[131]["q_cmd"][0] = bad[130]["q_cmd"][0] + 0.5  # 50 rad/s in one tick
    found = audit(bad, LIM)
    assert {(v.tick, v.quantity.split(" (")[0]) for v in found} >= {
        (50, "q[1]"), (90, "ee z"), (131, "q_cmd[0] speed")}
    # the 80 N push with its protective stop removed from the record
    _, precs = read_trace(pushed[1])
    assert audit(precs, LIM) == []
    for r in precs:
        r["events"] = [e for e in r["events"] if e["kind"] != "protective_stop"]
    found = audit(precs, LIM)
    assert [v.quantity for v in found] == ["mean force without a protective stop (N)"]


def test_the_audit_cli_reads_the_header_robot_and_exits_1_on_a_violation(normal, tmp_path,
                                                                          capsys):
    _, path = normal
    lines = path.read_text(encoding="utf-8").splitlines()
    rec = json.loads(lines[20])
    rec["ee_pose"][0] += 0.5  # a 0.5 m jump in 10 ms
    lines[20] = json.dumps(rec)
    bad = tmp_path / "bad.jsonl"
    bad.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert main(["audit", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "tick 19: ee speed (m/s) = " in out and "(iiwa)" in out


def test_graph_at_reads_a_v2_trace_by_tick(normal, tmp_path, capsys):
    _, path = normal
    out = tmp_path / "g.dot"
    assert main(["graph", str(TAPPING), "--at", f"{path}:1", "-o", str(out)]) == 0
    assert "wins arm" in out.read_text(encoding="utf-8")
    _, recs = read_trace(path)
    assert main(["graph", str(TAPPING), "--at", f"{path}:{len(recs) + 1}"]) == 2
    assert f"has no tick {len(recs) + 1}" in capsys.readouterr().err


def test_every_run_of_this_folder_is_audited(audited_runs):
    """The shared fixture (tests/conftest.py) taps this run too and finds its records."""
    run(load(TAPPING), RunConfig(seed=1, intention="none", duration=0.5))
    assert len(audited_runs) == 1
    tap, robot = audited_runs[0]
    assert robot == "iiwa" and len(tap.records) == 50
    assert audit(tap.records, LIM) == []
    keep = tap.records[10]["q_cmd"][2]
    tap.records[10]["q_cmd"][2] = LIM.q_min[2] - 0.1
    assert audit(tap.records, LIM)  # what the fixture would report at teardown
    tap.records[10]["q_cmd"][2] = keep


def _explained(capsys, *argv):
    rc = main(["explain", *argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _gapless(lines):
    import re

    out = []
    for ln in lines:
        m = re.search(r"\((\d+\.\d+) m away", ln)
        out.append((re.sub(r"\(\d+\.\d+ m away", "(… m away", ln), float(m[1]) if m else 0.0))
    return out


def _why_lines(out):
    return [ln[4:] for ln in out.splitlines() if ln.startswith("  - ")]


def test_explain_the_last_tick_gives_the_run_summarys_reasons(normal, pushed, capsys):
    for res, path in (normal, pushed):
        assert not res.accomplished and res.why
        rc, out, _ = _explained(capsys, str(path))
        assert rc == 0 and "task NOT accomplished (the last tick)" in out
        # the summary's first reason is the duration; the rest come from the state. The
        # summary measures the gap after the last tick's 9 control periods, the trace at it.
        got, want = _gapless(_why_lines(out)), _gapless(res.why[1:])
        assert [g for g, _ in got] == [w for w, _ in want]
        for (_, g), (_, w) in zip(got, want, strict=True):
            assert g == pytest.approx(w, abs=0.003)  # m: ≤ 9 ms at 0.25 m/s
    assert "a protective stop was still latched" in "\n".join(pushed[0].why)


def test_explain_a_tick_and_a_node_why_it_won_or_lost(normal, capsys):
    _, path = normal
    _, recs = read_trace(path)
    k = next(i for i, r in enumerate(recs) if r["winners"]["arm"] is not None)
    winner = recs[k]["winners"]["arm"]
    rc, out, _ = _explained(capsys, f"{path}:{recs[k]['tick']}", winner.rsplit("/", 1)[-1])
    assert rc == 0 and f"tick {recs[k]['tick']} of {len(recs)}" in out
    assert f"{winner}:" in out and "  wins arm" in out and "(Eq. 2)" in out
    loser = next(n for n, v in recs[k]["nodes"].items() if v["competing"] and n != winner)
    rc, out, _ = _explained(capsys, f"{path}:{recs[k]['tick']}", loser)
    assert rc == 0 and f"  loses arm to {winner.rsplit('/', 1)[-1]} (μ " in out
    # a tick where hole(3) is finished: the task is open, its tap is accomplished
    done = next(i for i, r in enumerate(recs)
                if any(e["kind"] == "accomplished" for e in r["events"]))
    rc, out, _ = _explained(capsys, f"{path}:{recs[done]['tick']}", "executeTapping(3)")
    assert rc == 0 and "\n  accomplished\n" in out
    assert "does not compete for arm: accomplished" in out


def test_explain_bad_input_exits_2_with_a_message(normal, tmp_path, capsys):
    _, path = normal
    _, recs = read_trace(path)
    for argv, msg in (
        ([f"{path}:{len(recs) + 1}"], f"has no tick {len(recs) + 1} (it has ticks 1 to "),
        ([f"{path}:-1"], "has no tick -1"),
        ([str(path), "nosuch(9)"], "no node 'nosuch(9)'"),
        ([f"{path}:3", "approach"], "no node 'approach'"),
        ([str(tmp_path / "absent.jsonl")], "cannot read trace"),
    ):
        rc, _, err = _explained(capsys, *argv)
        assert rc == 2 and msg in err, (argv, err)
    v1 = tmp_path / "v1.jsonl"  # a v1 trace: tick records without a header
    v1.write_text("\n".join(path.read_text(encoding="utf-8").splitlines()[1:4]) + "\n",
                  encoding="utf-8")
    rc, _, err = _explained(capsys, str(v1))
    assert rc == 2 and "not a trace v2" in err


def test_the_docs_explain_example_prints_what_it_shows(tmp_path, capsys, monkeypatch):
    import re
    import shlex

    text = (ROOT / "docs" / "trace.md").read_text("utf-8")
    block = re.search(r"```console\n(.*?)```", text[text.index("## Explaining a tick"):], re.S)
    assert block is not None
    lines = block[1].splitlines()
    cmds = [i for i, ln in enumerate(lines) if ln.startswith("$ ")]
    assert len(cmds) == 2
    monkeypatch.chdir(ROOT)  # the example's paths are relative to the repository
    trace = tmp_path / "run.jsonl"

    def argv(line):
        return [str(trace) + a[len("run.jsonl"):] if a.startswith("run.jsonl") else a
                for a in shlex.split(line[2:].replace("approach(3)", "'approach(3)'"))[1:]]

    assert main(argv(lines[cmds[0]])) == 1  # not accomplished in 3 s: exit 1
    capsys.readouterr()
    assert main(argv(lines[cmds[1]])) == 0
    out = capsys.readouterr().out.replace(str(trace), "run.jsonl")
    assert out.splitlines() == lines[cmds[1] + 1:]
