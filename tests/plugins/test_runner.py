"""Plugins in the closed loop: lifecycle, the Cartesian reference, effects, sensors, determinism."""

from __future__ import annotations

import numpy as np

from hrcdsl.audit import audit, read_limits, read_trace
from hrcdsl.lang import check_source
from hrcdsl.runner import YIELD_TIME, RunConfig, run

LOG: list[str] = []

APPROACH = """
import numpy as np
from hrcdsl.plugins.api import Arg, Behavior, BehaviorSignature, Sensor, SensorSignature, Writes
from tests.plugins import test_runner

class Approach(Behavior):
    '''Pull the reference straight toward a target at 0.1 m/s; done within 1 cm.'''
    signature = BehaviorSignature("approach", (Arg("goal", "target"), Arg("speed", "number")),
                                  effects=(Writes("near", "bool"),), finishes_target=True)

    def start(self, ctx):
        test_runner.LOG.append(f"start {ctx.node.rsplit('/', 1)[-1]} {ctx.arg_keys['goal']}")
        self.x = np.array(ctx.ee_position, dtype=float)

    def step(self, ctx):
        goal = ctx.args["goal"]
        d = goal - self.x
        n = float(np.linalg.norm(d))
        stepsize = ctx.args["speed"] * ctx.dt
        self.x = goal.copy() if n <= stepsize else self.x + d / n * stepsize
        ctx.reference.set(self.x)
        if float(np.linalg.norm(goal - ctx.ee_position)) < 0.05:
            ctx.write("near", True)

    def accomplished(self, ctx):
        return bool(np.linalg.norm(ctx.args["goal"] - ctx.ee_position) < 0.01)

    def stop(self, ctx):
        test_runner.LOG.append(f"stop {ctx.node.rsplit('/', 1)[-1]}")

class Ticker(Sensor):
    signature = SensorSignature("ticker", (Writes("ticks", "number"),))
    def start(self, ctx):
        self.n = 0
        test_runner.LOG.append("sensor start")
    def update(self, ctx):
        self.n += 1
        ctx.write("ticks", self.n)
    def stop(self, ctx):
        test_runner.LOG.append("sensor stop")
"""

PROGRAM = """\
plugin "{module}"
resource arm
target a at (0.55, -0.08, 0.35) radius 0.02
target b at (0.55, 0.08, 0.35) radius 0.02
var near = false
var ticks = 0
var seen = false
schema(s, [(ga, ticks >= 3), (gb, near), (mark, ticks > 2)], seen).
behavior ga approach(a, 0.1) on arm
behavior gb approach(b, 0.1) on arm
behavior mark monitor until seen
"""


class Still:
    """An operator who never touches the robot (``target`` for the run's bookkeeping)."""

    target = "a"

    def force(self, t, x, v, robot_tapping=False, robot_goal=None):
        return np.zeros(3)

    def notify_accomplished(self, key, t):
        self.target = "b"


def _program(plugin_module, extra_root=""):
    mod = plugin_module("approach_plugin", APPROACH)
    src = PROGRAM.format(module=mod).replace("(mark, ticks > 2)], seen)",
                                             "(mark, ticks > 2)], reached(b))")
    r = check_source(src, "t.hrc")
    assert r.ok, r.diagnostics
    return r.program


def test_a_plugin_behavior_drives_the_robot_through_the_reference(plugin_module, tmp_path):
    LOG.clear()
    program = _program(plugin_module)
    trace = tmp_path / "t.jsonl"
    res = run(program, RunConfig(intention="none", duration=8.0, trace=str(trace)),
              operator=Still())
    assert res.accomplished, res.why
    assert res.order[:1] == ("a",)  # finishes_target: the operator's target is credited
    # started only once its releaser (written by the sensor before the tick) held, stopped
    # when accomplished; the sensor lives for the whole run
    assert LOG == ["sensor start", "start ga a", "stop ga", "start gb b", "stop gb",
                   "sensor stop"]
    header, ticks = read_trace(trace)
    # the sensor's writes reach the world state before each tick's releasers
    assert [r["world"]["ticks"] for r in ticks[:3]] == [1, 2, 3]
    assert ticks[0]["drive"] is None and ticks[3]["drive"]["primitive"] == "approach"
    assert header["structure"]["s/ga"]["behavior"]["primitive"] == "approach"
    # the robot went where the plugin's reference led it, within the robot's limits
    assert audit(ticks, read_limits(header["robot"])) == []
    ee = np.array(ticks[-1]["ee_position"])
    assert np.linalg.norm(ee - np.array([0.55, 0.08, 0.35])) < 0.02


def test_runs_with_plugins_are_deterministic(plugin_module, tmp_path):
    program = _program(plugin_module)
    outs = []
    for i in range(2):
        path = tmp_path / f"t{i}.jsonl"
        run(program, RunConfig(intention="none", duration=3.0, trace=str(path)), operator=Still())
        outs.append(path.read_text())
    assert outs[0] == outs[1]


def test_an_effect_written_by_a_behavior_is_applied_like_then(plugin_module):
    # 'near' becomes true only through the plugin's write; gb's releaser reads it
    LOG.clear()
    program = _program(plugin_module)
    res = run(program, RunConfig(intention="none", duration=8.0), operator=Still())
    assert res.accomplished and "start gb b" in LOG


COUNTING = """
from hrcdsl.plugins.api import Behavior, BehaviorSignature, Sensor, SensorSignature, Writes
from tests.plugins import test_runner

class Count(Behavior):
    signature = BehaviorSignature("count", moves=False, rate="control",
                                  effects=(Writes("steps", "number"),))
    def start(self, ctx):
        self.n = 0
        test_runner.LOG.append(f"dt {ctx.dt}")
    def step(self, ctx):
        self.n += 1
        ctx.write("steps", self.n)
    def accomplished(self, ctx):
        return self.n >= 250

class Fast(Sensor):
    signature = SensorSignature("fast", (Writes("samples", "number"),), rate="control")
    def start(self, ctx):
        self.n = 0
    def update(self, ctx):
        self.n += 1
        ctx.write("samples", self.n)
"""


def test_control_rate_plugins_step_every_control_period(plugin_module):
    LOG.clear()
    mod = plugin_module("counting_plugin", COUNTING)
    src = (f'plugin "{mod}"\ntarget a at (0.55, 0.0, 0.35) radius 0.02\n'
           "var steps = 0\nvar samples = 0\n"
           "schema(s, [(c, true)], steps >= 250 and samples > 0).\nbehavior c count\n")
    r = check_source(src, "t.hrc")
    assert r.ok, r.diagnostics
    res = run(r.program, RunConfig(intention="none", duration=2.0), operator=Still())
    assert res.accomplished, res.why
    assert LOG == ["dt 0.001"]
    # 250 control periods after its start at the first tick, seen at the next tick after that
    assert 0.25 <= res.execution_time <= 0.27


class PushBack:
    """A person who wants ``a`` and holds 15 N toward it (−y) while the robot drives to ``b``."""

    target = "a"

    def force(self, t, x, v, robot_tapping=False, robot_goal=None):
        return np.array([0.0, -15.0, 0.0]) if 0.5 <= t <= 3.0 else np.zeros(3)

    def notify_accomplished(self, key, t):
        pass


def test_the_robot_yields_to_a_push_against_a_plugin_behaviors_motion(plugin_module, tmp_path):
    """A plugin primitive has no goal: the guard reads the pull of its reference (issue 16)."""
    mod = plugin_module("approach_plugin", APPROACH)
    src = (f'plugin "{mod}"\nresource arm\n'
           "target a at (0.55, -0.08, 0.35) radius 0.02\n"
           "target b at (0.55, 0.12, 0.35) radius 0.02\n"
           "var near = false\nvar ticks = 0\n"
           "schema(s, [(gb, true)], reached(b)).\n"
           "behavior gb approach(b, 0.02) on arm\n")
    r = check_source(src, "t.hrc")
    assert r.ok, r.diagnostics
    trace = tmp_path / "t.jsonl"
    res = run(r.program, RunConfig(intention="none", duration=4.0, trace=str(trace)),
              operator=PushBack())
    assert res.yields >= 1, res.why
    _, ticks = read_trace(trace)
    kinds = [e["kind"] for rec in ticks for e in rec["events"]]
    assert kinds.count("yield") == res.yields and "yield_end" in kinds  # let go at 3 s
    assert res.longest_push <= YIELD_TIME + 0.011
    # while it yields the person moves the robot toward a (−y), against the plugin's pull
    y = [rec["ee_position"][1] for rec in ticks if rec.get("yielding")]
    assert y and y[-1] < y[0] - 0.01, y[:3]
