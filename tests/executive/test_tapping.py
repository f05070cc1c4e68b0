"""Tick-table tests of the executive on the tapping WM (paper Fig. 8)."""

import json
import math

import numpy as np
import pytest

from hrcdsl.errors import HrcError
from hrcdsl.executive import (
    BALANCED,
    HUMAN_GUIDED,
    TARGET_GUIDED,
    Executive,
    ExecutiveError,
    ObservationError,
    ScriptedIntention,
    UnknownNodeError,
)
from hrcdsl.executive.programs import HOLES, ProgramBuilder, T, cond, tapping_program, var
from tests.executive.exec_support import node, obs

ABOVE1 = (0.50, -0.25, 0.35)  # above hole 1, outside every area
FAR = (0.2, 0.6, 0.6)


def ex_(mode="proactive", **kw):
    return Executive(tapping_program(mode=mode), **kw)


def test_presets_match_fig4():
    assert (TARGET_GUIDED, BALANCED, HUMAN_GUIDED) == (0.15, 0.4, 0.75)


def test_tick_table_full_tap_cycle():
    ex = ex_()
    tap1 = node("executeTapping", 1)
    # (observation, winner, drive primitive, enabled approaches, newly)
    table = [
        (obs(0.00, ABOVE1), node("approach", 1), "reach", {1, 2, 3, 4, 5}, ()),
        (obs(0.01, HOLES[0]), tap1, "tap", set(), (node("approach", 1),)),
        (obs(0.02, HOLES[0]), tap1, "tap", set(), ()),
        (
            obs(0.03, HOLES[0], primitive_done=frozenset({tap1})),
            node("approach", 2),  # the nearest remaining hole
            "reach",
            {1, 2, 3, 4, 5},  # approach(1) is enabled again but retired (task 1 is done)
            ("tapping/tappingTask(1)", tap1),
        ),
    ]
    for o, winner, prim, approaches, newly in table:
        d = ex.tick(o)
        assert d.winners == {"arm": winner}, o.time
        assert d.drive is not None and d.drive.primitive == prim and d.drive.node == winner
        en = {i for i in range(1, 6) if ex.view(node("approach", i)).enabled}
        assert en == approaches, o.time
        assert d.newly_accomplished == newly, o.time
    assert not ex.view(node("approach", 1)).competing
    assert ex.world["tapped(1)"] is True
    assert ex.world["busy"] is False  # inside hole 1's area but it is tapped
    assert not d.accomplished


def test_whole_task_accomplished_after_five_taps():
    ex = ex_()
    for i in range(1, 6):
        ex.tick(obs(i, HOLES[i - 1]))
        done = frozenset({node("executeTapping", i)})
        d = ex.tick(obs(i + 0.5, HOLES[i - 1], primitive_done=done))
    assert d.accomplished
    assert d.winners == {"arm": None} and d.drive is None and d.candidates == ()
    assert "tapping" in d.newly_accomplished


def test_effects_applied_exactly_once():
    ex = ex_()
    tap1 = node("executeTapping", 1)
    ex.tick(obs(0, HOLES[0]))
    ex.tick(obs(1, HOLES[0], primitive_done=frozenset({tap1})))
    assert ex.world["tapped(1)"] is True
    ex.set_variable("tapped(1)", False)  # the operator undoes it by hand
    ex.tick(obs(2, HOLES[0], primitive_done=frozenset({tap1})))
    assert ex.world["tapped(1)"] is False  # the latched behavior does not fire again
    assert ex.view(tap1).accomplished


def test_disabled_behavior_never_wins_even_if_best():
    ex = ex_()
    ex.set_variable("tool", "drill")
    d = ex.tick(obs(0, ABOVE1))
    assert d.winners == {"arm": None} and d.drive is None
    assert not ex.view(node("approach", 1)).enabled


def test_candidates_are_targets_of_open_behaviors():
    ex = ex_()
    d = ex.tick(obs(0, HOLES[1]))
    assert d.candidates == ("hole(2)",)  # busy: only hole 2's tap is open


def test_mu_values_eq_1_3_4_5():
    src = ScriptedIntention({"hole(2)": [(0.0, 0.8)]})
    ex = ex_(balance=0.4, intention=src, d_max=1.0)
    p = np.array([0.4, 0.0, 0.4])
    ex.tick(obs(0, p))
    v = ex.view(node("approach", 2))
    d = float(np.linalg.norm(np.array(HOLES[1]) - p))
    a = (1.0 - d) / 1.0
    h = (0.8 - 0.5) / 0.5
    assert v.t == 1.0
    assert v.a == pytest.approx(a) and v.h == pytest.approx(h) and v.s_h == pytest.approx(0.8)
    assert v.mu == pytest.approx(1.0 + 0.4 * h + 0.6 * a)
    # planned-path length overrides the straight line (Eq. 4's d(i))
    ex.tick(obs(1, p, path_lengths={"hole(2)": 0.9}))
    assert ex.view(node("approach", 2)).a == pytest.approx(0.1)
    # beyond d_MAX the accessibility is clipped to 0
    ex.tick(obs(2, p, path_lengths={"hole(2)": 3.0}))
    assert ex.view(node("approach", 2)).a == 0.0


def test_edge_weights_scale_task_influence():
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    b.target(T("p", 1), (0.3, 0, 0))
    b.target(T("p", 2), (0.0, 0, 0))
    b.schema(T("root"), [(T("g", 1), cond(True), 2.0), (T("g", 2), cond(True), 0.5)])
    b.schema(T("g", 1), [(T("r", 1), cond(True), 1.5)])
    b.schema(T("g", 2), [(T("r", 2), cond(True))])
    b.behavior(T("r", 1), "reach", T("p", 1), ["arm"], cond(False))
    b.behavior(T("r", 2), "reach", T("p", 2), ["arm"], cond(False))
    ex = Executive(b.build(balance=0.0))
    d = ex.tick(obs(0, (0, 0, 0)))
    assert ex.view("root/g(1)/r(1)").t == pytest.approx(3.0)
    assert ex.view("root/g(2)/r(2)").t == pytest.approx(0.5)
    assert d.winners["arm"] == "root/g(1)/r(1)"  # farther, but task-emphasised


# --- modes -----------------------------------------------------------------


def test_passive_mode_drives_only_inside_the_target_area():
    ex = ex_("passive")
    d = ex.tick(obs(0, ABOVE1))
    assert d.winners["arm"] == node("approach", 1) and d.drive is None
    near = np.add(HOLES[0], (0.0, 0.0, 0.05))  # inside the 0.06 m area, not reached
    d = ex.tick(obs(1, near))
    # inside the area: busy, approaches disabled, nothing to do until reached
    assert d.drive is None
    d = ex.tick(obs(2, HOLES[0]))
    assert d.drive is not None and d.drive.primitive == "tap"


def test_passive_mode_reach_adjusts_inside_area():
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    b.target(T("p"), (0.5, 0, 0), 0.01, 0.1)
    b.schema(T("root"), [(T("go"), cond(True))])
    b.behavior(T("go"), "reach", T("p"), ["arm"], cond(var("reached(p)")))
    ex = Executive(b.build(mode="passive"))
    assert ex.tick(obs(0, (0, 0, 0))).drive is None
    d = ex.tick(obs(1, (0.45, 0, 0)))
    assert d.drive is not None and d.drive.target == "p"
    assert np.allclose(d.drive.position, (0.5, 0, 0))


def test_proactive_drives_at_once():
    d = ex_("proactive").tick(obs(0, ABOVE1))
    assert d.drive is not None and d.drive.target == "hole(1)"
    assert np.allclose(d.drive.position, HOLES[0])


def test_guided_waits_for_force_guidance_then_again_after_each_subtask():
    ex = ex_("guided", guidance_force=3.0, guidance_time=0.2)
    push = np.array([0.0, 5.0, 0.0])
    assert ex.tick(obs(0.0, ABOVE1)).drive is None  # waits at the start too
    assert ex.tick(obs(0.1, ABOVE1, human_force=push)).drive is None  # not yet sustained
    assert ex.tick(obs(0.2, ABOVE1, human_force=push)).drive is None
    d = ex.tick(obs(0.35, ABOVE1, human_force=push))
    assert d.drive is not None and d.drive.primitive == "reach"
    assert ex.tick(obs(0.4, ABOVE1)).drive is not None  # stays guided once recognised
    d = ex.tick(obs(0.5, HOLES[0]))
    assert d.drive is not None and d.drive.primitive == "tap"  # operations always drive
    tap1 = node("executeTapping", 1)
    d = ex.tick(obs(0.6, HOLES[0], primitive_done=frozenset({tap1})))
    assert d.winners["arm"] is not None and d.drive is None  # waits again
    assert ex.tick(obs(0.7, HOLES[0], human_force=push)).drive is None
    assert "waiting for hand guidance" in str(ex.explain(d.winners["arm"]))
    # a brief push that stops resets the timer
    assert ex.tick(obs(0.8, HOLES[0])).drive is None
    assert ex.tick(obs(0.85, HOLES[0], human_force=push)).drive is None


def test_guided_nan_force_is_a_clear_error():
    with pytest.raises(ObservationError, match="human_force"):
        ex_("guided").tick(obs(0, ABOVE1, human_force=np.array([math.nan, 0.0, 0.0])))


def test_guided_intention_counts_as_guidance():
    src = ScriptedIntention({"hole(1)": [(0.0, 0.9)]})
    d = ex_("guided", intention=src).tick(obs(0, ABOVE1))
    assert d.drive is not None and d.drive.target == "hole(1)"


# --- dynamic allocation -------------------------------------------------------


def _with_spare():
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    b.target(T("p", 1), (0.5, 0, 0))
    b.target(T("p", 2), (0.1, 0, 0))
    b.schema(T("root"), [(T("r", 1), cond(True))])
    b.behavior(T("r", 1), "reach", T("p", 1), ["arm"], cond(False))
    b.behavior(T("r", 2), "reach", T("p", 2), ["arm"], cond(False))
    b.schema(T("extra"), [(T("r", 2), cond(True))])
    return b.build(balance=0.0)


def test_allocate_and_remove_while_running():
    ex = Executive(_with_spare())
    assert ex.tick(obs(0, (0, 0, 0))).winners["arm"] == "root/r(1)"
    nid = ex.allocate(T("extra"))
    assert nid == "root/extra"
    d = ex.tick(obs(1, (0, 0, 0)))
    assert d.winners["arm"] == "root/extra/r(2)"
    assert "p(2)" in d.candidates
    ex.remove("root/extra")
    assert "root/extra/r(2)" not in ex.node_ids()
    assert ex.tick(obs(2, (0, 0, 0))).winners["arm"] == "root/r(1)"
    with pytest.raises(ExecutiveError, match="already allocated"):
        ex.allocate(T("r", 1))
    with pytest.raises(ExecutiveError, match="no schema"):
        ex.allocate(T("nothing"))
    with pytest.raises(UnknownNodeError):
        ex.remove("root/nope")
    with pytest.raises(ExecutiveError, match="root"):
        ex.remove("root")


def test_winner_names_stay_right_when_indices_shift():
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    b.target(T("p", 1), (0.1, 0, 0))
    b.target(T("p", 2), (0.3, 0, 0))
    b.schema(T("root"), [(T("r", 1), cond(True)), (T("r", 2), cond(True))])
    for i in (1, 2):
        b.behavior(T("r", i), "reach", T("p", i), ["arm"], cond(False))
    ex = Executive(b.build(balance=0.0), hysteresis=0.05)
    assert ex.tick(obs(0, (0, 0, 0))).winners["arm"] == "root/r(1)"
    ex.remove("root/r(1)")  # r(2) takes r(1)'s array slot
    d = ex.tick(obs(1, (0, 0, 0)))
    assert d.winners["arm"] == "root/r(2)" and d.drive.node == "root/r(2)"


def test_allocation_guard_against_self_containing_schema():
    b = ProgramBuilder(T("loop"))
    b.schema(T("loop"), [(T("loop"), cond(True))])
    with pytest.raises(ExecutiveError, match="contains itself"):
        Executive(b.build())


# --- explanations and trace -------------------------------------------------------


def test_explain_disabled_names_the_failing_atom():
    ex = ex_()
    ex.tick(obs(0, HOLES[0]))
    text = str(ex.explain(node("approach", 2)))
    assert "disabled" in text and "tool == tap and not busy" in text and "busy = true" in text
    ex2 = ex_()
    ex2.set_variable("tool", "drill")
    ex2.tick(obs(0, ABOVE1))
    e = ex2.explain(node("approach", 1))
    assert not e.enabled and "tool = drill" in str(e)


def test_explain_won_and_lost():
    ex = ex_()
    ex.tick(obs(0, ABOVE1))
    won = ex.explain(node("approach", 1))
    assert won.won == ("arm",) and "won arm" in str(won) and "drives the robot" in str(won)
    lost = ex.explain(node("approach", 3))
    assert lost.lost == (("arm", node("approach", 1)),)
    assert "lost arm to " + node("approach", 1) in str(lost) and "μ =" in str(lost)
    anc = ex.explain("tapping/tappingTask(2)")
    assert "not accomplished" in str(anc) and "tapped(2) = false" in str(anc)


def test_explain_ancestor_releaser():
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    b.variable("go", "bool", False)
    b.target(T("p"), (0.5, 0, 0))
    b.schema(T("root"), [(T("g"), cond(var("go")))])
    b.schema(T("g"), [(T("r"), cond(True))])
    b.behavior(T("r"), "reach", T("p"), ["arm"], cond(False))
    ex = Executive(b.build())
    ex.tick(obs(0, (0, 0, 0)))
    text = str(ex.explain("root/g/r"))
    assert "ancestor root/g" in text and "go = false" in text


def test_trace_record_round_trips_and_has_the_brief_fields():
    ex = ex_(intention=ScriptedIntention({"hole(2)": [(0.0, 0.7)]}))
    ex.tick(obs(0.5, ABOVE1))
    rec = ex.record()
    line = json.dumps(rec)
    assert json.loads(line) == rec
    assert rec["time"] == 0.5 and rec["winners"] == {"arm": node("approach", 2)}
    assert rec["world"]["tool"] == "tap" and rec["derived"]["busy"] is False
    n2 = rec["nodes"][node("approach", 2)]
    assert set(n2) >= {"enabled", "accomplished", "mu", "t", "a", "h", "s_h", "released"}
    assert n2["s_h"] == pytest.approx(0.7) and n2["h"] == pytest.approx(0.4)
    assert rec["nodes"]["tapping"]["a"] is None
    assert rec["drive"]["node"] == node("approach", 2)
    assert rec["robot"]["hole(1)"]["reached"] is False


def test_same_inputs_same_trace():
    def run():
        ex = ex_(intention=ScriptedIntention({"hole(3)": [(0.0, 0.2), (1.0, 0.9)]}))
        out = []
        for k in range(30):
            p = np.add(ABOVE1, (0.005 * k, 0.01 * k, -0.004 * k))
            ex.tick(obs(k / 30, p))
            out.append(json.dumps(ex.record(), sort_keys=True))
        return out

    assert run() == run()


# --- bad input ------------------------------------------------------------------


@pytest.mark.parametrize("bad", [(math.nan, 0, 0), (0, math.inf, 0), (0, 0)])
def test_bad_ee_position_is_a_clear_error(bad):
    with pytest.raises(ObservationError, match="ee_position"):
        ex_().tick(obs(0, bad))


def test_nan_score_is_sanitised_to_zero_and_never_wins_as_nan():
    src = ScriptedIntention({"hole(5)": lambda t: math.nan, "hole(4)": lambda t: 7.0})
    ex = ex_(balance=1.0, intention=src)
    d = ex.tick(obs(0, ABOVE1))
    assert ex.view(node("approach", 5)).s_h == 0.0
    assert ex.view(node("approach", 4)).s_h == 1.0  # clipped to [0, 1]
    assert d.winners["arm"] == node("approach", 4)
    assert all(math.isfinite(ex.view(n).mu) for n in ex.node_ids())


def test_other_bad_inputs():
    ex = ex_()
    with pytest.raises(ObservationError, match="path length"):
        ex.tick(obs(0, ABOVE1, path_lengths={"hole(1)": math.nan}))
    with pytest.raises(ObservationError, match="time"):
        ex.tick(obs(math.nan, ABOVE1))
    with pytest.raises(UnknownNodeError, match="no node"):
        ex.tick(obs(0, ABOVE1, primitive_done=frozenset({"tapping/nope"})))
    with pytest.raises(UnknownNodeError):
        ex.explain("nope")
    with pytest.raises(ExecutiveError, match="is a bool"):
        ex.set_variable("tapped(1)", 3)
    with pytest.raises(ExecutiveError, match="unknown variable"):
        ex.set_variable("nope", True)
    with pytest.raises(ExecutiveError, match="computed by the executive"):
        ex.set_variable("busy", True)
    for kw in ({"balance": 1.5}, {"balance": math.nan}, {"mode": "lazy"}, {"d_max": 0.0},
               {"hysteresis": -1.0}):
        with pytest.raises(HrcError):
            Executive(tapping_program(), **kw)


def test_hysteresis_keeps_the_incumbent_until_margin():
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    b.target(T("p", 1), (-0.5, 0, 0))
    b.target(T("p", 2), (0.5, 0, 0))
    b.schema(T("root"), [(T("r", 1), cond(True)), (T("r", 2), cond(True))])
    for i in (1, 2):
        b.behavior(T("r", i), "reach", T("p", i), ["arm"], cond(False))
    prog = b.build(balance=0.0)
    plain, sticky = Executive(prog), Executive(prog, hysteresis=0.1)
    for ex in (plain, sticky):
        assert ex.tick(obs(0, (-0.1, 0, 0))).winners["arm"] == "root/r(1)"
    # slightly past the middle: plain argmax switches, hysteresis keeps r(1)
    assert plain.tick(obs(1, (0.02, 0, 0))).winners["arm"] == "root/r(2)"
    assert sticky.tick(obs(1, (0.02, 0, 0))).winners["arm"] == "root/r(1)"
    assert sticky.tick(obs(2, (0.2, 0, 0))).winners["arm"] == "root/r(2)"


def test_multi_resource_behavior_wins_only_if_it_leads_all():
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    b.resource("gripper")
    b.target(T("p", 1), (0.1, 0, 0))
    b.target(T("p", 2), (0.2, 0, 0))
    b.target(T("p", 3), (0.0, 0, 0))
    b.schema(T("root"), [(T("both"), cond(True)), (T("armonly"), cond(True)),
                         (T("grip"), cond(True))])
    b.behavior(T("both"), "hold", T("p", 1), ["arm", "gripper"], cond(False))
    b.behavior(T("armonly"), "reach", T("p", 3), ["arm"], cond(False))
    b.behavior(T("grip"), "hold", T("p", 2), ["gripper"], cond(False))
    ex = Executive(b.build(balance=0.0))
    d = ex.tick(obs(0, (0, 0, 0)))  # armonly leads arm; both leads gripper but not arm
    assert d.winners == {"arm": "root/armonly", "gripper": None}
    text = str(ex.explain("root/both"))
    assert "leads gripper but not every resource it needs (arm led by root/armonly)" in text
    d = ex.tick(obs(1, (0.1, 0, 0)))  # now both leads both resources
    assert d.winners == {"arm": "root/both", "gripper": "root/both"}
