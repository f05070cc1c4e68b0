"""The simulated user study of the paper's Table 3: passive vs guided vs proactive.

A population of simulated operators (:mod:`~hrcdsl.study.population`) runs
a task file in each interaction mode (paired design) on the closed loop of
:mod:`hrcdsl.runner`, spread over worker processes
(:mod:`~hrcdsl.study.execute`); each run gives a
:class:`~hrcdsl.study.records.RunRecord`; :mod:`~hrcdsl.study.stats`
summarises them per mode (mean ± std) and tests modes pairwise (Wilcoxon
signed-rank, Pratt zeros); :mod:`~hrcdsl.study.report` renders the Markdown,
:mod:`~hrcdsl.study.plots` the figures, :mod:`~hrcdsl.study.output` the
results folder.

>>> from hrcdsl.study import sample_population
>>> people = sample_population(3, 0, ["hole(1)", "hole(2)"])
>>> [p.index for p in people], sorted(people[0].order)
([0, 1, 2], ['hole(1)', 'hole(2)'])

Importing this package imports neither pybullet nor torch; the runs do, in
the worker processes.
"""

from __future__ import annotations

from hrcdsl.study.execute import (
    MODES,
    RunTask,
    StudyConfig,
    StudyResult,
    default_workers,
    execute_run,
    parse_modes,
    run_study,
)
from hrcdsl.study.population import Person, person_seed, sample_person, sample_population
from hrcdsl.study.records import RunRecord, read_csv, write_csv
from hrcdsl.study.report import markdown_report, paper_table, results_table, tests_table
from hrcdsl.study.stats import MeanStd, ModeSummary, PairedTest, paired_tests, summarize

__all__ = [
    "MODES",
    "MeanStd",
    "ModeSummary",
    "PairedTest",
    "Person",
    "RunRecord",
    "RunTask",
    "StudyConfig",
    "StudyResult",
    "default_workers",
    "execute_run",
    "markdown_report",
    "paired_tests",
    "paper_table",
    "parse_modes",
    "person_seed",
    "read_csv",
    "results_table",
    "run_study",
    "sample_person",
    "sample_population",
    "summarize",
    "tests_table",
    "write_csv",
]
