"""The Fig. 4 reproduction (issue 3, item 9) and the `hrcdsl graph` command (item 7)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrcdsl.cli import main
from hrcdsl.executive import BALANCED, HUMAN_GUIDED, TARGET_GUIDED, Executive
from hrcdsl.executive.fig4 import simulate
from hrcdsl.executive.graph import to_dot
from hrcdsl.executive.programs import HOLES, tapping_program
from tests.executive.exec_support import obs

ROOT = Path(__file__).resolve().parents[2]
TAPPING = ROOT / "examples" / "tapping.hrc"


def test_fig4_target_guided_reaches_wp4_later():
    tg, bal, hg = (simulate(m) for m in (TARGET_GUIDED, BALANCED, HUMAN_GUIDED))
    for run in (tg, bal, hg):
        assert set(run.winner[:30].tolist()) <= {0, 1}  # WP1/WP2 win at the start
        assert run.winner[-1] == 3  # WP4 wins in the end
        assert (run.h[:35] == 0).all()  # s_h < λ: human guidance neglected at first
    # the human stimulus is highest for WP4 and zero for WP1/WP2 once guidance counts
    assert (tg.h[60:, 3] > tg.h[60:, 2]).all() and (tg.h[60:, :2] == 0).all()
    t_tg, t_bal, t_hg = tg.first_win(4), bal.first_win(4), hg.first_win(4)
    assert t_tg is not None and t_bal is not None and t_hg is not None
    assert t_tg > t_bal and t_tg > t_hg
    assert t_bal <= 60 and t_hg <= 60  # "immediately" after s_h rises past λ (~step 40)
    assert 2 in tg.winner[t_bal:t_tg].tolist()  # target-guided: WP3 wins in between


def test_fig4_figure_is_drawn(tmp_path):
    from hrcdsl.executive.fig4 import plot

    out = tmp_path / "fig4.png"
    plot(str(out))
    assert out.stat().st_size > 10_000
    assert (ROOT / "docs" / "figures" / "fig4.png").exists()


def _tapping_dot(record=None):
    ex = Executive(tapping_program())
    if record is not None:
        return to_dot(ex, record)
    return to_dot(ex)


def test_dot_uses_fig8_visual_language():
    ex = Executive(tapping_program())
    ex.tick(obs(0, HOLES[0]))
    dot = to_dot(ex)
    line = {ln.split(" [")[0].strip().strip('"'): ln for ln in dot.splitlines() if " [" in ln}
    assert "style=dashed" in line["tapping/tappingTask(1)"]  # abstract: dashed
    assert "style=solid" in line["tapping/tappingTask(1)/approach(1)"]  # behavior: solid
    assert "#d7191c" in line["tapping/tappingTask(2)/approach(2)"]  # disabled (busy): red
    assert "#1a9641" in line["tapping/tappingTask(1)/executeTapping(1)"]  # enabled: green
    assert "wins arm" in line["tapping/tappingTask(1)/executeTapping(1)"]
    edge = next(ln for ln in dot.splitlines() if '-> "tapping/tappingTask(2)/approach(2)"' in ln)
    assert 'label="tool == tap and not busy"' in edge and "#d7191c" in edge


def test_dot_from_trace_record():
    ex = Executive(tapping_program())
    ex.tick(obs(0, HOLES[0]))
    rec = json.loads(json.dumps(ex.record()))
    fresh = Executive(tapping_program())  # initial state: colours must come from the record
    dot = to_dot(fresh, rec)
    assert dot == to_dot(ex, rec)
    edge = next(ln for ln in dot.splitlines() if '-> "tapping/tappingTask(2)/approach(2)"' in ln)
    assert "#d7191c" in edge


def test_graph_command_dot_and_at(tmp_path, capsys):
    from hrcdsl.lang import load

    assert main(["graph", str(TAPPING)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("digraph WM {") and "style=dashed" in out
    ex = Executive(load(TAPPING))
    trace = tmp_path / "t.jsonl"
    with trace.open("w") as fh:
        for k in range(3):
            ex.tick(obs(k, HOLES[0] if k == 2 else (0.5, -0.25, 0.4)))
            fh.write(json.dumps(ex.record()) + "\n")
    assert main(["graph", str(TAPPING), "--at", f"{trace}:2", "-o", str(tmp_path / "g.dot")]) == 0
    assert "wins arm" in (tmp_path / "g.dot").read_text()
    assert main(["graph", str(TAPPING), "--at", f"{trace}:9"]) == 2
    assert "has no tick 9 (it has ticks 1..3)" in capsys.readouterr().err
    assert main(["graph", str(TAPPING), "--at", "nofile.jsonl:x"]) == 2


def test_graph_svg_without_dot_says_how_to_install(tmp_path):
    env = dict(os.environ, PATH=str(tmp_path))  # a PATH without Graphviz
    res = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", "graph", str(TAPPING), "--format", "svg"],
        capture_output=True, text=True, env=env, timeout=120, check=False,
    )
    assert res.returncode == 2
    assert "apt-get install graphviz" in res.stderr and "--format dot" in res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz not installed")
def test_graph_svg_with_dot(tmp_path):
    out = tmp_path / "g.svg"
    assert main(["graph", str(TAPPING), "--format", "svg", "-o", str(out)]) == 0
    svg = out.read_text()
    assert "<svg" in svg and "approach(1)" in svg


def test_shipped_tapping_example_behaves_like_the_python_build():
    from hrcdsl.lang import load

    a, b = Executive(load(TAPPING)), Executive(tapping_program())
    assert set(a.node_ids()) == set(b.node_ids())
    path = [np.add(HOLES[0], (0.0, 0.0, 0.2 - 0.01 * k)) for k in range(21)]
    for k, p in enumerate(path):
        done = frozenset({"tapping/tappingTask(1)/executeTapping(1)"}) if k == 20 else frozenset()
        da, db = a.tick(obs(k, p, primitive_done=done)), b.tick(obs(k, p, primitive_done=done))
        assert dict(da.winners) == dict(db.winners), k
        assert da.candidates == db.candidates
    assert a.world["tapped(1)"] is True


EXAMPLES = sorted((ROOT / "examples").glob("*.hrc"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_shipped_example_runs_through_the_executive(path):
    from hrcdsl.lang import load

    ex = Executive(load(path))
    rng = np.random.default_rng(0)
    targets = [np.asarray(t.position) for t in ex.program.targets.values()]
    for k in range(60):
        goal = targets[k // 10 % len(targets)] if targets else np.zeros(3)
        p = goal + rng.normal(0.0, 0.03, 3)
        d = ex.tick(obs(k / 100, p))
        json.dumps(ex.record())
        for r, w in d.winners.items():
            if w is not None:
                assert all(ex.view(w).mu >= ex.view(c).mu for c in ex.competitors(r))
