"""`hrcdsl sweep`: the grid, the tidy runs.csv, the table and plots, bad input, resume."""

import csv
from pathlib import Path

import pytest

from hrcdsl.cli import main
from hrcdsl.errors import UsageError
from hrcdsl.study.records import FIELDS
from hrcdsl.study.sweep import LEAD, SweepConfig, parse_floats, parse_list, run_sweep

ROOT = Path(__file__).resolve().parents[2]
TAPPING = str(ROOT / "examples" / "tapping.hrc")


def test_lists_parse_and_bad_lists_are_usage_errors():
    assert parse_floats("0, 0.5,1", "--balance") == (0.0, 0.5, 1.0)
    assert parse_list(None, "--robot") == (None,)
    assert parse_list("1,2;2,1", "--operator", sep=";") == ("1,2", "2,1")
    for spec, match in [("0,x", "not a number"), ("0.5,0.5", "twice"), (",", "empty")]:
        with pytest.raises(UsageError, match=match):
            parse_floats(spec, "--balance")


def test_the_grid_varies_m_h_slowest_and_every_cell_is_a_valid_study():
    cfg = SweepConfig(balances=(0.0, 1.0), intentions=("lstm", "none"), people=2)
    cells = cfg.cells()
    assert [(c.study.balance, c.study.intention) for c in cells] == [
        (0.0, "lstm"), (0.0, "none"), (1.0, "lstm"), (1.0, "none")]
    assert [c.index for c in cells] == [0, 1, 2, 3]
    with pytest.raises(UsageError, match="--balance"):
        SweepConfig(balances=(0.0, 2.0))


@pytest.mark.parametrize("extra, match", [
    (["--balance", "0,1.5"], "--balance"),
    (["--balance", "0,zero"], "not a number"),
    (["--intention", "lstm,psychic"], "'psychic'"),
    (["--modes", "passive,flying"], "unknown mode 'flying'"),
    (["--operator", "1,1,2,3,4"], "lists hole(1) 2 times"),
    (["--people", "0"], "--people"),
    (["--address", "auto"], "--executor ray"),
])
def test_bad_options_exit_2_and_write_nothing(tmp_path, capsys, extra, match):
    out = tmp_path / "out"
    assert main(["sweep", TAPPING, "--quiet", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hrcdsl sweep: error:") and match in err, err
    assert not out.exists()


def test_help_has_examples(capsys):
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    out = capsys.readouterr().out
    assert "hrcdsl sweep examples/tapping.hrc --balance 0,0.5,1 --people 4 --executor ray" in out
    for opt in ("--balance", "--intention", "--robot", "--operator", "--executor", "--resume"):
        assert opt in out


@pytest.mark.slow
def test_a_small_sweep_writes_a_tidy_csv_a_table_and_plots_and_resumes(tmp_path, capsys):
    out = tmp_path / "sw"
    rc = main(["sweep", TAPPING, "--balance", "0,1", "--people", "2",
               "--modes", "passive,proactive", "--duration", "1", "--workers", "2",
               "--quiet", "--out", str(out)])
    assert rc == 0
    with (out / "runs.csv").open(encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == [*LEAD, *FIELDS]
    assert len(rows) == 2 * 2 * 2  # cells x people x modes
    assert [(r["cell"], r["balance"], r["person"], r["mode"]) for r in rows[:4]] == [
        ("0", "0.0", "0", "passive"), ("0", "0.0", "0", "proactive"),
        ("0", "0.0", "1", "passive"), ("0", "0.0", "1", "proactive")]
    assert {r["balance"] for r in rows[4:]} == {"1.0"}
    for person in ("0", "1"):  # the same people in every cell
        mine = [r for r in rows if r["person"] == person]
        assert len({(r["seed"], r["stiffness"], r["operator_order"]) for r in mine}) == 1
    printed = capsys.readouterr().out
    assert "| m_h | Modality | Overall effort (N·s)" in printed
    assert "| m_h = 0 | overall effort | Passive − Proactive | 2 |" in printed
    for name in ("table.md", "effort.png", "time.png", "sweep.json"):
        assert (out / name).is_file(), name

    before = (out / "runs.csv").read_bytes()
    cfg = SweepConfig(balances=(0.0, 1.0), people=2, modes=("passive", "proactive"),
                      duration=1.0, workers=2)
    again = run_sweep(TAPPING, cfg, out=out, resume=True)  # everything is there: nothing runs
    assert again.resumed == again.total == 8 and again.workers == 0
    assert (out / "runs.csv").read_bytes() == before
