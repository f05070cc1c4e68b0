"""Real (short) study runs: identical results whatever the worker count; outputs written."""

from pathlib import Path

import pytest

from hrcdsl.cli import main
from hrcdsl.study import StudyConfig, read_csv, run_study

ROOT = Path(__file__).resolve().parents[2]
TAPPING = ROOT / "examples" / "tapping.hrc"


@pytest.mark.slow
def test_same_results_with_one_and_two_workers(tmp_path):
    cfg = dict(people=2, seed=5, modes=("passive", "proactive"), duration=3.0, trace_person=None)
    one = run_study(TAPPING, StudyConfig(workers=1, **cfg))
    two = run_study(TAPPING, StudyConfig(workers=2, **cfg))
    assert one.workers == 1 and two.workers == 2
    assert len(one.records) == 4 and not one.crashed
    assert one.records == two.records  # every field but wall_time
    assert [(r.person, r.mode) for r in two.records] == [
        (0, "passive"), (0, "proactive"), (1, "passive"), (1, "proactive")]
    assert one.summaries == two.summaries
    assert {r.effort for r in one.records} != {0.0}  # the people did push
    # paired design: the same person (order, parameters, seed) in both modes
    for i in range(2):
        a, b = (r for r in one.records if r.person == i)
        assert (a.operator_order, a.seed, a.stiffness) == (b.operator_order, b.seed, b.stiffness)


@pytest.mark.slow
def test_cli_writes_the_results_folder(tmp_path, capsys):
    out = tmp_path / "res"
    rc = main(["study", str(TAPPING), "--people", "2", "--modes", "guided,proactive",
               "--duration", "2", "--workers", "2", "--seed", "3", "--quiet", "--out", str(out)])
    assert rc == 0  # runs that ran out of time are reported, not fatal
    printed = capsys.readouterr().out
    assert "| Modality | Overall effort (N·s)" in printed
    assert "| Guided |" in printed and "| Proactive |" in printed
    assert "Passive" not in printed.split("| Modality")[1].split("Paired")[0]
    assert "not accomplished within 2 s" in printed
    for name in ("runs.csv", "table.md", "effort.png", "time.png", "traces.png", "traces.csv"):
        assert (out / name).is_file(), name
    assert not list(out.glob("*.jsonl"))  # condensed into traces.csv
    recs = read_csv(out / "runs.csv")
    assert len(recs) == 4 and {r.mode for r in recs} == {"guided", "proactive"}
    assert (out / "table.md").read_text(encoding="utf-8").count("| overall effort |") == 1
