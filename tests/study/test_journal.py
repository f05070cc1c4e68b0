"""runs.csv as a journal: rows visible as they are appended, a cut-short line dropped, order."""

import math

import pytest

from hrcdsl.errors import HrcError
from hrcdsl.study.records import FIELDS, Journal, RunRecord, read_csv

KEYS = ("hole(1)", "hole(2)")


def rec(person, mode, effort=1.0):
    return RunRecord(person=person, mode=mode, seed=person, balance=0.5, intention="lstm",
                     operator_order=KEYS, order=KEYS, accomplished=True, in_order=True,
                     execution_time=9.0, effort=effort, wrong_approaches=0, protective_stops=0,
                     faults=0, ticks=90, stiffness=300.0, damping=15.0, plan_time=3.0,
                     reaction_delay=0.2, max_force=60.0, noise_std=0.5, wall_time=4.0)


def test_each_append_is_in_the_file_at_once(tmp_path):
    j = Journal(tmp_path / "runs.csv")
    j.open()
    j.append((), rec(1, "guided"))
    assert read_csv(tmp_path / "runs.csv") == (rec(1, "guided"),)  # before close
    j.append((), rec(0, "passive"))
    assert len(read_csv(tmp_path / "runs.csv")) == 2
    j.rewrite([((), rec(0, "passive")), ((), rec(1, "guided"))])  # study order at the end
    assert [(r.person, r.mode) for r in read_csv(tmp_path / "runs.csv")] == [
        (0, "passive"), (1, "guided")]
    assert not (tmp_path / "runs.csv.tmp").exists()


def test_a_line_cut_short_by_a_kill_is_dropped_and_lead_cells_come_back(tmp_path):
    j = Journal(tmp_path / "runs.csv", lead=("cell", "robot"))
    j.open([(("0", ""), rec(0, "passive"))])
    j.append(("1", "iiwa"), rec(0, "passive", effort=math.nan))
    j.close()
    text = (tmp_path / "runs.csv").read_text(encoding="utf-8")
    (tmp_path / "runs.csv").write_text(text + "2,iiwa,0,pass", encoding="utf-8")
    rows = Journal(tmp_path / "runs.csv", lead=("cell", "robot")).load()
    assert [cells for cells, _ in rows] == [("0", ""), ("1", "iiwa")]
    assert math.isnan(rows[1][1].effort)


def test_a_journal_of_another_command_is_refused(tmp_path):
    (tmp_path / "runs.csv").write_text(",".join(FIELDS) + "\n", encoding="utf-8")
    assert Journal(tmp_path / "runs.csv").load() == []
    with pytest.raises(HrcError, match=r"not the runs\.csv of this command"):
        Journal(tmp_path / "runs.csv", lead=("cell",)).load()
    assert Journal(tmp_path / "missing.csv").load() == []
