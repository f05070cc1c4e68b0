"""Real (short) study runs: identical results whatever the worker count; outputs written."""

from pathlib import Path

import pytest

from hrcdsl.cli import main
from hrcdsl.study import StudyConfig, read_csv, run_study

ROOT = Path(__file__).resolve().parents[2]
TAPPING = ROOT / "examples" / "tapping.hrc"


@pytest.mark.slow
def test_one_worker_and_the_cli_on_two_workers_give_the_same_runs(tmp_path, capsys):
    one = run_study(TAPPING, StudyConfig(people=2, seed=3, modes=("guided", "proactive"),
                                         duration=2.0, workers=1, trace_person=None))
    assert one.workers == 1 and len(one.records) == 4 and not one.crashed
    assert [(r.person, r.mode) for r in one.records] == [
        (0, "guided"), (0, "proactive"), (1, "guided"), (1, "proactive")]
    assert {r.effort for r in one.records} != {0.0}  # the people did push
    for i in range(2):  # paired design: the same person in both modes
        a, b = (r for r in one.records if r.person == i)
        assert (a.operator_order, a.seed, a.stiffness) == (b.operator_order, b.seed, b.stiffness)

    out = tmp_path / "res"
    rc = main(["study", str(TAPPING), "--people", "2", "--modes", "guided,proactive",
               "--duration", "2", "--workers", "2", "--seed", "3", "--quiet", "--out", str(out)])
    assert rc == 0  # runs that ran out of time are reported, not fatal
    two = read_csv(out / "runs.csv")
    assert two == one.records  # every field but wall/CPU time, through the CSV

    printed = capsys.readouterr().out
    assert "| Modality | Overall effort (N·s)" in printed
    assert "| Guided |" in printed and "| Proactive |" in printed
    assert "| Passive |" not in printed
    assert "not accomplished within 2 s" in printed
    for name in ("runs.csv", "table.md", "effort.png", "time.png", "traces.png", "traces.csv"):
        assert (out / name).is_file(), name
    assert not list(out.glob("*.jsonl"))  # condensed into traces.csv
    assert (out / "table.md").read_text(encoding="utf-8").count("| overall effort |") == 1
