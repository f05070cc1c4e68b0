"""Running the study: every person in every mode, spread over worker processes.

A run is a pure function of ``(task file, person, mode, study settings)``:
the person's parameters, target order and run seed come from the study seed
and the person's index (:mod:`hrcdsl.study.population`), nothing depends on
which worker runs it or when, and the records are sorted by ``(person,
mode)`` at the end — so the results are identical whatever ``workers`` is.
Workers are fresh ``spawn``-ed processes (pybullet and torch keep per-process
state; nothing is inherited from the caller) limited to one BLAS/torch thread
each, so ``workers`` processes use ``workers`` cores.

A run that raises is recorded with its ``error`` (metrics NaN) and the study
goes on; if *every* run failed on bad input (an :class:`HrcError`, e.g. a
target out of reach or an unknown robot), :func:`run_study` raises it.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures import wait as _wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import TYPE_CHECKING, cast

from hrcdsl.errors import HrcError, UsageError
from hrcdsl.ltm import MODES
from hrcdsl.study.population import Person, sample_population
from hrcdsl.study.records import RunRecord, failed_record
from hrcdsl.study.stats import ModeSummary, PairedTest, paired_tests, summarize

if TYPE_CHECKING:
    from hrcdsl.executive import Executive
    from hrcdsl.ltm import Mode, Program
    from hrcdsl.runner import IntentionChoice

BAD_INPUT = "bad input: "
"""Prefix of :attr:`RunRecord.error` when the run raised an :class:`HrcError`."""

Progress = Callable[[int, int, RunRecord], None]
"""Progress callback: ``(runs done, runs in total, the record just finished)``."""


def default_workers() -> int:
    """The cores this process may use (``os.sched_getaffinity`` where available)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def parse_modes(spec: str | Sequence[str]) -> tuple[str, ...]:
    """``"passive,guided,proactive"`` (or a sequence) → validated, de-duplicated modes."""
    items = spec.split(",") if isinstance(spec, str) else list(spec)
    out: list[str] = []
    for it in items:
        m = it.strip().lower()
        if not m:
            continue
        if m not in MODES:
            raise UsageError(
                f"--modes: unknown mode {it.strip()!r}; choose from {', '.join(MODES)}")
        if m in out:
            raise UsageError(f"--modes lists {m} twice")
        out.append(m)
    if not out:
        raise UsageError("--modes is empty; give e.g. passive,guided,proactive")
    return tuple(out)


@dataclass(frozen=True)
class StudyConfig:
    """The study's settings (SI units).

    ``people`` population size (the paper: 40); ``seed`` the study seed
    (≥ 0); ``balance`` m_h of Eq. 3 for every run (the paper: 0.5);
    ``modes`` which modes to run, in table order; ``workers`` processes
    (``None``: all cores); ``duration`` simulated s before a run gives up;
    ``intention`` ``lstm``/``geometric``/``none`` or ``None`` (the runner's
    default); ``robot`` overrides the file's robot; ``order`` one target
    order for everyone (``"1,3,5,2,4"`` or keys; ``None``: each person draws
    their own); ``trace_person`` whose runs write a per-tick trace
    (``None``: nobody).
    """

    people: int = 40
    seed: int = 0
    balance: float = 0.5
    modes: tuple[str, ...] = MODES
    workers: int | None = None
    duration: float = 150.0
    intention: str | None = None
    robot: str | None = None
    order: str | None = None
    trace_person: int | None = 0

    def __post_init__(self) -> None:
        if not (isinstance(self.people, int) and self.people >= 1):
            raise UsageError(f"--people must be an integer >= 1, got {self.people!r}")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise UsageError(f"--seed must be an integer >= 0, got {self.seed!r}")
        if not (math.isfinite(self.balance) and 0.0 <= self.balance <= 1.0):
            raise UsageError(f"--balance is m_h and must lie in [0, 1], got {self.balance:g}")
        object.__setattr__(self, "modes", parse_modes(self.modes))
        if self.workers is not None and not (isinstance(self.workers, int) and self.workers >= 1):
            raise UsageError(f"--workers must be an integer >= 1, got {self.workers!r}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise UsageError(f"--duration must be > 0 s, got {self.duration:g}")
        if self.intention not in (None, "lstm", "geometric", "none"):
            raise UsageError(f"--intention must be lstm, geometric or none, got {self.intention!r}")
        if self.trace_person is not None and not 0 <= self.trace_person < self.people:
            raise UsageError(f"trace_person must be in 0..{self.people - 1}")


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run (picklable)."""

    file: str
    person: Person
    mode: str
    balance: float
    duration: float
    intention: str | None
    robot: str | None
    trace: str | None = None


@dataclass(frozen=True)
class StudyResult:
    """What :func:`run_study` produced.

    ``records`` one per (person, mode), sorted by person then mode;
    ``summaries`` one per mode; ``tests`` the paired tests; ``traces`` mode →
    trace file of :attr:`StudyConfig.trace_person`; ``wall_time`` s.
    """

    file: str
    config: StudyConfig
    people: tuple[Person, ...]
    records: tuple[RunRecord, ...]
    summaries: tuple[ModeSummary, ...]
    tests: tuple[PairedTest, ...]
    traces: dict[str, Path] = field(default_factory=dict)
    wall_time: float = 0.0
    workers: int = 1

    @property
    def failures(self) -> tuple[RunRecord, ...]:
        """Runs that crashed, did not accomplish the task, or not in the person's order."""
        return tuple(r for r in self.records if not r.success)

    @property
    def crashed(self) -> tuple[RunRecord, ...]:
        """Runs that raised instead of running to their end."""
        return tuple(r for r in self.records if not r.ok)


def execute_run(task: RunTask) -> RunRecord:
    """Load the task file and run one person in one mode (the worker's job)."""
    p = task.person
    try:
        from hrcdsl.lang import load
        from hrcdsl.runner import RunConfig, run

        program = load(task.file)
        cfg = RunConfig(
            mode=cast("Mode", task.mode), balance=task.balance, robot=task.robot,
            operator=p.order, operator_params=p.params, seed=p.seed, duration=task.duration,
            intention=cast("IntentionChoice | None", task.intention), trace=task.trace,
        )
        t0, c0 = time.perf_counter(), time.process_time()
        res = run(program, cfg)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    except HrcError as exc:
        return failed_record(p.index, task.mode, p.seed, task.balance, p.order, p.params,
                             BAD_INPUT + str(exc))
    except Exception as exc:  # a bug in a run must not lose the other runs
        return failed_record(p.index, task.mode, p.seed, task.balance, p.order, p.params,
                             f"{type(exc).__name__}: {exc}")
    return RunRecord(
        person=p.index, mode=task.mode, seed=p.seed, balance=float(res.balance),
        intention=res.intention, operator_order=tuple(res.operator_order),
        order=tuple(res.order), accomplished=bool(res.accomplished),
        in_order=bool(res.in_operator_order), execution_time=float(res.execution_time),
        effort=float(res.effort), wrong_approaches=int(res.wrong_approaches),
        protective_stops=int(res.protective_stops), faults=int(res.faults),
        ticks=int(res.ticks), stiffness=p.params.stiffness, damping=p.params.damping,
        plan_time=p.params.plan_time, reaction_delay=p.params.reaction_delay,
        max_force=p.params.max_force, noise_std=p.params.noise_std, wall_time=wall,
        cpu_time=cpu,
    )


def _init_worker() -> None:
    """One compute thread per worker (set before torch or BLAS start); no pybullet banner.

    pybullet prints its build banner on stderr when imported; a worker imports
    it here with fd 2 briefly pointed at the null device (it keeps stderr
    for anything else) and has fd 1 on the null device (a worker has nothing to
    say on stdout: results and errors come back in the records).
    """
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = "1"
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        saved = os.dup(2)
    except OSError:  # pragma: no cover - keep the banner rather than fail
        return
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        with contextlib.suppress(ImportError):  # the run will report it
            import pybullet  # noqa: F401
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def study_tasks(file: str, config: StudyConfig, people: Sequence[Person],
                trace_dir: Path | None = None) -> list[RunTask]:
    """The runs of the study, person-major (person 0 in every mode, then person 1, …)."""
    tasks: list[RunTask] = []
    for person in people:
        for mode in config.modes:
            trace = None
            if trace_dir is not None and person.index == config.trace_person:
                trace = str(trace_dir / f"trace-person{person.index}-{mode}.jsonl")
            tasks.append(RunTask(file=file, person=person, mode=mode, balance=config.balance,
                                 duration=config.duration, intention=config.intention,
                                 robot=config.robot, trace=trace))
    return tasks


def fixed_order(program: Program, spec: str, wm: Executive | None = None) -> tuple[str, ...]:
    """``--operator``'s one order for everyone, as target keys, checked against the task.

    An order the task cannot finish (a hole listed twice, too short, not
    released in turn, longer than needed) is bad input, not a study of stuck
    runs: raises :class:`HrcError` (see
    :func:`hrcdsl.executive.structure.check_order` and
    :func:`hrcdsl.executive.orders.dry_run`). ``wm`` reuses an executive of
    ``program``.
    """
    from hrcdsl.executive import Executive
    from hrcdsl.executive.orders import dry_run
    from hrcdsl.executive.structure import check_order
    from hrcdsl.sim.operator import resolve_order

    order = resolve_order(spec, list(program.targets))
    check_order((wm if wm is not None else Executive(program)).views(), order)
    problem = dry_run(program, order).problem
    if problem is not None:
        raise UsageError(problem)
    return order


def followable(program: Program, people: Sequence[Person]) -> tuple[Person, ...]:
    """The people with orders the task can follow (the run command's default-order rule).

    A drawn order is cut to what the task needs (a subtask shared by two
    tasks is done once) and, when releasers forbid it, replaced by a seeded
    order the task can follow (:func:`hrcdsl.executive.orders.feasible_order`
    from the person's seed). Tapping and pick-and-place orders are unchanged.
    """
    from dataclasses import replace

    from hrcdsl.executive.orders import dry_run, feasible_order

    out: list[Person] = []
    for person in people:
        check = dry_run(program, person.order)
        if check.accomplished:
            order = person.order[:check.used]
        else:
            order = feasible_order(program, person.seed) or person.order
        out.append(person if order == person.order else replace(person, order=order))
    return tuple(out)


def run_study(file: str | os.PathLike[str], config: StudyConfig | None = None, *,
              trace_dir: str | os.PathLike[str] | None = None,
              progress: Progress | None = None) -> StudyResult:
    """Run the study of task file ``file``; see the module docstring.

    ``trace_dir`` (optional) receives ``trace-person<i>-<mode>.jsonl`` of
    :attr:`StudyConfig.trace_person`. Raises :class:`ProgramError` when the
    file has errors, :class:`HrcError` for other bad input.
    """
    from hrcdsl.lang import load

    cfg = config or StudyConfig()
    path = str(Path(file))
    program = load(path)  # ProgramError with diagnostics on a bad file
    keys = list(program.targets)
    if not keys:
        raise HrcError(f"{path} declares no targets: there is nothing to study")
    from hrcdsl.executive import Executive
    from hrcdsl.executive.structure import visit_groups

    wm = Executive(program)
    fixed = fixed_order(program, cfg.order, wm) if cfg.order is not None else None
    people = followable(program, sample_population(cfg.people, cfg.seed, keys, fixed,
                                                   visit_groups(wm.views())))
    tdir = None
    if trace_dir is not None and cfg.trace_person is not None:
        tdir = Path(trace_dir)
        tdir.mkdir(parents=True, exist_ok=True)
    tasks = study_tasks(path, cfg, people, tdir)
    workers = min(cfg.workers or default_workers(), len(tasks))
    t0 = time.perf_counter()
    records = _execute(tasks, workers, progress)
    wall = time.perf_counter() - t0
    order = {m: i for i, m in enumerate(cfg.modes)}
    records.sort(key=lambda r: (r.person, order[r.mode]))
    bad = [r for r in records if r.error.startswith(BAD_INPUT)]
    if bad and len(bad) == len(records):
        raise HrcError(bad[0].error[len(BAD_INPUT):])
    traces = {t.mode: Path(t.trace) for t in tasks
              if t.trace is not None and Path(t.trace).is_file()}
    return StudyResult(
        file=path, config=cfg, people=people, records=tuple(records),
        summaries=summarize(records, cfg.modes), tests=paired_tests(records, cfg.modes),
        traces=traces, wall_time=wall, workers=workers,
    )


def _execute(tasks: Sequence[RunTask], workers: int,
             progress: Progress | None) -> list[RunRecord]:
    records: list[RunRecord] = []
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                               initializer=_init_worker)
    try:
        futures: list[Future[RunRecord]] = [pool.submit(execute_run, t) for t in tasks]
        pending = set(futures)
        while pending:
            done, pending = _wait(pending, return_when="FIRST_COMPLETED")
            for fut in sorted(done, key=futures.index):
                try:
                    rec = fut.result()
                except BrokenProcessPool as exc:
                    raise HrcError(
                        f"a study worker process died ({exc}); rerun with --workers 1 to see "
                        "which run kills it"
                    ) from None
                records.append(rec)
                if progress is not None:
                    progress(len(records), len(tasks), rec)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return records
