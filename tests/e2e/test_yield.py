"""Never fight the person (issue 16 item 1): the robot yields to a sustained push against it.

The bound checked here, from the person's side (the force their hand
applies each control period, the end effector and where the robot drives
on its own): a force of at least FIGHT_FORCE pointing more than 60° away
from the robot's heading toward its goal is never held for longer than
FIGHT_TIME. The robot yields at ``YIELD_FORCE`` after ``YIELD_TIME`` on its
filtered force; the margins cover the force filter's lag and one executive
period (docs/run.md, "Never fight the person").
"""

from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrcdsl.lang import load
from hrcdsl.runner import YIELD_COS, YIELD_FORCE, YIELD_TIME, RunConfig, run
from hrcdsl.sim.operator import OperatorParams, SimulatedOperator

ROOT = Path(__file__).resolve().parents[2]
TAPPING = load(ROOT / "examples" / "tapping.hrc")
TARGETS = {k: np.asarray(t.position, dtype=float) for k, t in TAPPING.targets.items()}
FIGHT_FORCE = 1.5 * YIELD_FORCE  # N
FIGHT_TIME = YIELD_TIME + 0.1  # s
DT = 0.001

torch.set_num_threads(1)


class PushingPerson:
    """A simulated person plus one extra push (N) from ``t0`` for ``length`` s; logs the fight."""

    def __init__(self, inner: SimulatedOperator, t0: float, length: float, push: np.ndarray):
        self.inner, self.t0, self.length, self.push = inner, t0, length, push
        self.fight = 0.0
        self.longest = 0.0

    @property
    def target(self):
        return self.inner.target

    def notify_accomplished(self, key, t):
        self.inner.notify_accomplished(key, t)

    def force(self, t, x, v, robot_tapping=False, robot_goal=None):
        f = self.inner.force(t, x, v, robot_tapping, robot_goal)
        if self.t0 <= t < self.t0 + self.length:
            f = f + self.push
        n = float(np.linalg.norm(f))
        against = False
        if robot_goal is not None and n >= FIGHT_FORCE:
            u = robot_goal - x
            d = float(np.linalg.norm(u))
            against = d > 1e-3 and float(f @ u) < YIELD_COS * n * d
        self.fight = self.fight + DT if against else 0.0
        self.longest = max(self.longest, self.fight)
        return f


@pytest.mark.slow
@pytest.mark.parametrize("intention", ["none", "geometric", "lstm"])
@settings(max_examples=2, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(order=st.permutations(list(TARGETS)), mode=st.sampled_from(["passive", "guided",
                                                                       "proactive"]),
       person=st.integers(0, 2**16), t0=st.floats(0.2, 3.0), length=st.floats(0.3, 3.0),
       push=st.tuples(st.floats(-35, 35), st.floats(-35, 35), st.floats(-35, 35)))
def test_a_person_never_holds_a_push_against_the_robot_for_long(intention, order, mode, person,
                                                                t0, length, push):
    params = OperatorParams.sample(np.random.default_rng(person))
    inner = SimulatedOperator(TARGETS, order, params, seed=person,
                              radii={k: t.radius for k, t in TAPPING.targets.items()})
    who = PushingPerson(inner, t0, length, np.array(push))
    r = run(TAPPING, RunConfig(mode=mode, seed=person, intention=intention, duration=5.0),
            operator=who)
    assert who.longest <= FIGHT_TIME, (who.longest, r.yields, r.events)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["passive", "guided", "proactive"])
def test_intention_none_accomplishes_the_tapping_task_in_every_mode(mode):
    r = run(TAPPING, RunConfig(mode=mode, seed=0, intention="none", duration=90.0))
    assert r.accomplished and r.order == r.operator_order, (r.order, r.why)
    assert r.protective_stops == 0


@pytest.mark.slow
def test_yields_are_in_the_summary_and_the_trace(tmp_path):
    import json

    trace = tmp_path / "t.jsonl"
    r = run(TAPPING, RunConfig(mode="guided", seed=0, intention="none", duration=90.0,
                               trace=str(trace)))
    assert r.yields >= 1 and not r.yielding_at_end
    assert sum(e.split(" ", 3)[2] == "yield:" for e in r.events) == r.yields
    recs = [json.loads(line) for line in trace.read_text(encoding="utf-8").splitlines()]
    assert any("yielding" in rec for rec in recs)
    kinds = [e["kind"] for rec in recs[1:] for e in rec["events"]]  # trace v2's events
    assert kinds.count("yield") == r.yields and "yield_end" in kinds
