"""Suite-wide test setup: CI's hypothesis profile, and the audit of every closed-loop run.

Under ``CI`` (set by CI for ``.ci/run``) hypothesis runs derandomized, without
its example database: the same commit draws the same examples, so a landing
never hinges on a lucky draw, while local runs keep exploring new examples
(``HRCDSL_HYPOTHESIS=random`` explores under CI too).

Every closed-loop run of the e2e and sim tests is audited (issue 15, item 5).

An autouse fixture taps :class:`hrcdsl.runner.ClosedLoop` for the tests
under ``tests/e2e`` and ``tests/sim``: each run's trace v2 tick records are
kept in memory (beside the run's own ``--trace`` file, if any; no JSON is
encoded for them) and, when the test ends, :func:`hrcdsl.audit.audit`
checks them against the robot file's limits; a violation fails the test.
The tap only adds what a traced run does anyway (one record per executive
tick), and the audit is one pass over the records.
"""

from __future__ import annotations

import io
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
if os.environ.get("CI") and os.environ.get("HRCDSL_HYPOTHESIS") != "random":
    settings.load_profile("ci")

@pytest.fixture(params=["fifo", "dev-zero", "directory"])
def hostile(request: pytest.FixtureRequest, tmp_path: Path) -> tuple[str, str]:
    """A path no reader may open (a FIFO, ``/dev/zero``, a directory) and the word
    its refusal must name."""
    if request.param == "fifo":
        p = tmp_path / "pipe"
        os.mkfifo(p)
        return str(p), "FIFO"
    if request.param == "dev-zero":
        return "/dev/zero", "character device"
    return str(tmp_path), "directory"


AUDITED = ("e2e", "sim")
"""The test folders whose runs are audited."""


@pytest.fixture(autouse=True)
def audited_runs(request: pytest.FixtureRequest) -> Iterator[list[Any]]:
    """Audit every run a test makes; yields the list of taps (one per run)."""
    parts = Path(str(request.node.path)).parts
    taps: list[Any] = []
    if "tests" not in parts or parts[parts.index("tests") + 1] not in AUDITED:
        yield taps
        return
    from hrcdsl import runner
    from hrcdsl.audit import audit, read_limits

    class Tap(runner.TraceWriter):
        """Keeps each tick record (the v2 fields) and feeds the run's own writer too."""

        def __init__(self, inner: runner.TraceWriter | None) -> None:
            super().__init__(io.StringIO())
            self.inner = inner
            self.records: list[dict[str, object]] = []

        def event(self, t: float, kind: str, cause: str) -> None:
            super().event(t, kind, cause)
            if self.inner is not None:
                self.inner.event(t, kind, cause)

        def write(self, record, ee_position, human_force, yielding=None, robot=None):  # type: ignore[no-untyped-def]
            if self.inner is not None:
                self.inner.write(record, ee_position, human_force, yielding, robot)
            self.records.append(self.build(record, ee_position, human_force, yielding, robot))

    original = runner.ClosedLoop.run

    def tapped(loop: runner.ClosedLoop) -> runner.RunResult:
        tap = Tap(loop.p.trace)
        loop.p.trace = tap
        taps.append((tap, loop.header.robot_source or loop.header.robot))
        return original(loop)

    mp = pytest.MonkeyPatch()
    mp.setattr(runner.ClosedLoop, "run", tapped)
    try:
        yield taps
    finally:
        mp.undo()
    failures = []
    for tap, robot in taps:
        found = audit(tap.records, read_limits(robot))
        failures.extend(f"{robot}: {v}" for v in found[:5])
    assert not failures, "audit of the test's runs:\n" + "\n".join(failures)
