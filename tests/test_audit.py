"""`hrcdsl audit`: recorded pybullet runs audit clean; each injected violation is found."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrcdsl.audit import AuditError, audit, read_limits, read_trace
from tests.control.limits_support import closed_loop, trace_v2

LIM = read_limits("iiwa")


@pytest.fixture(scope="module")
def reach_trace():
    rec = closed_loop("iiwa", lambda t: np.array([0.0, 8.0 * np.sin(3 * t), 0.0]), 2500,
                      target=np.array([0.5, -0.25, 0.2]))
    return trace_v2(rec)


@pytest.fixture(scope="module")
def stop_trace():
    def dipping(t):
        return np.array([0.0, 80.0 if round(t * 1000) % 100 != 99 else 0.0, 0.0])

    return trace_v2(closed_loop("iiwa", dipping, 600))


def test_recorded_runs_audit_clean(reach_trace, stop_trace):
    assert audit(reach_trace, LIM) == []
    assert audit(stop_trace, LIM) == []
    assert any(e["kind"] == "protective_stop" for r in stop_trace for e in r["events"])


def _quantities(found):
    return {v.quantity.split(" (")[0] for v in found}


def test_each_injected_violation_is_reported(reach_trace, stop_trace):
    tr = copy.deepcopy(reach_trace)
    tr[40]["q_cmd"][3] = LIM.q_max[3] + 0.01  # beyond the joint's limit
    tr[60]["ee_pose"][2] = LIM.box_min[2] - 0.02  # below the floor (also a speed jump)
    tr[80]["qd"][5] = 3.5  # rad/s, limit 2.36
    tr[100]["ee_pose"][:2] = [0.02, 0.0]  # into the base column
    found = audit(tr, LIM)
    qs = _quantities(found)
    assert {"q_cmd[3]", "ee z", "qd[5]", "ee speed", "ee distance from the base axis"} <= qs
    assert {v.tick for v in found} >= {40, 60, 80, 100}
    assert str(found[0]).startswith("tick 40: q_cmd[3] (rad) = ")
    # the push without its stop: the mean force stays above 50 N with no protective_stop
    no_stop = copy.deepcopy(stop_trace)
    for r in no_stop:
        r["events"] = [e for e in r["events"] if e["kind"] != "protective_stop"]
        r["wrench_raw"][1] = 80.0
    assert "mean force without a protective stop" in _quantities(audit(no_stop, LIM))


def _write(path: Path, records, header=None) -> Path:
    lines = ([json.dumps(header)] if header else []) + [json.dumps(r) for r in records]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "hrcdsl.cli", "audit", *args],
                          capture_output=True, text=True, check=False)


def test_cli_exit_codes(tmp_path, reach_trace):
    clean = _write(tmp_path / "clean.jsonl", reach_trace,
                   {"format": "hrcdsl-trace", "version": 2, "robot": "iiwa"})
    r = _cli(str(clean))
    assert r.returncode == 0 and "0 violations (iiwa)" in r.stdout
    bad = copy.deepcopy(reach_trace)
    bad[10]["q"][0] = 4.0
    r = _cli(str(_write(tmp_path / "bad.jsonl", bad)), "--robot", "iiwa")
    assert r.returncode == 1 and "tick 10: q[0] (rad) = 4" in r.stdout
    (tmp_path / "junk.jsonl").write_text("{not json\n", encoding="utf-8")
    r = _cli(str(tmp_path / "junk.jsonl"))
    assert r.returncode == 2 and "not JSON" in r.stderr and "Traceback" not in r.stderr
    r = _cli(str(tmp_path / "absent.jsonl"))
    assert r.returncode == 2


def test_read_trace_errors(tmp_path):
    p = tmp_path / "a.jsonl"
    p.write_text("[1, 2]\n", encoding="utf-8")
    with pytest.raises(AuditError, match="JSON object"):
        read_trace(p)


def test_the_docs_example_prints_what_its_comments_say(capsys):
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "trace.md").read_text("utf-8")
    block = re.findall(r"```python\n(.*?)```", text, re.S)[-1]
    exec(compile(block, "docs/trace.md", "exec"), {"__name__": "__doc__"})
    expected = [ln[2:] for ln in block.splitlines() if ln.startswith("# tick")]
    assert capsys.readouterr().out.splitlines() == expected


def test_a_hostile_trace_path_is_refused_not_read(hostile):
    path, word = hostile
    with pytest.raises(AuditError, match=word):
        read_trace(path)
