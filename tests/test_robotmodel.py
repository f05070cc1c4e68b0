"""The one robot model (hrcdsl/robotmodel.py): keep-outs, reach margin, paths; check == run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.errors import HrcError
from hrcdsl.lang import check_source
from hrcdsl.robotmodel import WorkspaceError, known_robots, parse_workspace, robot_info

HOSTILE = {  # issue 15: inside the reach sphere, yet not to be driven to
    (0.0, 0.0, 0.10): "base keep-out",
    (0.0, 0.0, 0.36): "base keep-out",
    (0.05, 0.0, 0.6): "base keep-out",
    (-0.55, 0.0, 0.2): "straight path",
    (0.0, 0.84, 0.60): "margin",
}


def _program(points, robot="iiwa"):
    lines = [f"robot {robot}", "resource arm"]
    for i, p in enumerate(points):
        lines.append(f"target t{i} at ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) radius 0.02")
    lines.append("var done = false")
    pairs = ", ".join(f"(b{i}, true)" for i in range(len(points)))
    lines.append(f"schema(main, [{pairs}], done).")
    lines += [f"behavior b{i} reach t{i} on arm" for i in range(len(points))]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("point", list(HOSTILE), ids=str)
def test_hostile_targets_are_refused(point):
    ws = robot_info("iiwa").workspace
    ((_, why),) = ws.unreachable_targets({"t": point})
    assert HOSTILE[point] in why
    assert ws.reach >= math.dist(point, ws.center)  # all inside the plain reach sphere


def test_good_targets_pass_and_home_matches_fk():
    from hrcdsl.control.kinematics import Kinematics
    from hrcdsl.control.robot import load_robot

    for name in known_robots():
        cfg = load_robot(name)
        ws = cfg.workspace
        assert ws.home is not None and ws.base_radius > 0 and ws.reach_margin > 0
        assert np.allclose(Kinematics(cfg).fk(cfg.home_q), ws.home, atol=1e-3)
        assert ws.contains(ws.home)
    ws = robot_info("iiwa").workspace
    assert ws.unreachable_targets({"a": (0.5, -0.25, 0.2), "b": (0.5, 0.25, 0.2)}) == []


def test_a_path_between_targets_through_the_base_column_is_refused():
    ws = robot_info("iiwa").workspace
    out = ws.unreachable_targets({"a": (0.1, 0.5, 0.3), "b": (0.1, -0.5, 0.3)})
    assert [k for k, _ in out] == ["b"] and "from target a" in out[0][1]


def test_excess_is_zero_inside_and_positive_outside():
    ws = robot_info("iiwa").workspace
    assert ws.excess((0.5, 0.0, 0.2)) == 0.0
    assert ws.excess((0.5, 0.0, 0.04)) == pytest.approx(0.01)
    assert ws.excess((0.0, 0.05, 0.8)) == pytest.approx(0.10)
    assert ws.excess((math.nan, 0.0, 0.2)) == math.inf


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [("reach", 0, "reach must be > 0"), ("base_radius", -1, "base_radius must be >= 0"),
     ("home", [0.0, 0.0, 0.2], "home is 0.000 m from the base axis"),
     ("reach_margin", 2.0, "below reach"), ("center", [0, 0], "has 2 values")],
)
def test_bad_workspace_tables(key, value, match):
    table = {"center": [0, 0, 0.36], "reach": 0.88, "box_min": [-1, -1, 0.05],
             "box_max": [1, 1, 1.2], "d_max": 1.2, "base_radius": 0.15}
    table[key] = value
    with pytest.raises(WorkspaceError, match=match):
        parse_workspace(table)


coord = st.floats(-0.9, 0.9, allow_nan=False)
points = st.lists(st.tuples(coord, coord, st.floats(0.0, 1.2, allow_nan=False)),
                  min_size=1, max_size=2)


def _compiled_elsewhere(pts):
    """The program compiled for some shipped robot that accepts the points (or None)."""
    for robot in known_robots():
        res = check_source(_program(pts, robot), "p.hrc")
        if res.ok:
            return res.program
    return None


@settings(max_examples=15, deadline=None)
@given(points)
def test_check_reports_exactly_what_run_refuses(pts):
    """E504 from `check` for the iiwa ⇔ the runner, told to use the iiwa, refuses (exit 2)."""
    from hrcdsl.runner import RunConfig, run

    res = check_source(_program(pts, "iiwa"), "p.hrc")
    flagged = {d.message.split()[1] for d in res.diagnostics if d.code == "E504"}
    prog = res.program if res.ok else _compiled_elsewhere(pts)
    if prog is None:
        return
    cfg = RunConfig(robot="iiwa", duration=0.005, intention="none", mode="passive")
    if flagged:
        with pytest.raises(HrcError, match=r"target t\d") as err:
            run(prog, cfg)
        assert str(err.value).split()[1] in flagged
    else:
        run(prog, cfg)  # starts: no refusal


def test_run_refuses_an_unreachable_target_before_any_motion(tmp_path):
    from hrcdsl.runner import RunConfig, run

    # (0, 0.80, 0.40) is fine for the iiwa but beyond the ur5's reach
    prog = check_source(_program([(0.0, 0.80, 0.40)], "iiwa"), "p.hrc").program
    trace = tmp_path / "t.jsonl"
    with pytest.raises(HrcError, match="beyond the robot's reach"):
        run(prog, RunConfig(robot="ur5", duration=1.0, intention="none", trace=str(trace)))
    assert not trace.exists()


def test_a_huge_coordinate_is_reported_short():
    """Issue 12: a 1e308 coordinate is no 309-digit number in the E504 message."""
    src = ("robot iiwa\nresource arm\ntarget t at (1e308, 0, 0.2) radius 0.02\n"
           "schema(main, [(b, true)], false).\nbehavior b reach t on arm\n")
    (d,) = [d for d in check_source(src).diagnostics if d.code == "E504"]
    assert "1e+308 m from the workspace centre" in d.message
    assert len(d.message) < 200
