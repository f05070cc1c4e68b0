"""runs.csv round trip, bad CSV files, the Markdown report, the plots."""

import dataclasses
import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.errors import HrcError
from hrcdsl.study.plots import box_plot, read_trace, trace_plot, write_trace_csv
from hrcdsl.study.records import FIELDS, RunRecord, read_csv, write_csv
from hrcdsl.study.report import format_p, markdown_report, paper_table, results_table
from hrcdsl.study.stats import paired_tests, summarize

KEYS = ("hole(1)", "hole(2)", "hole(3)")
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def rec(person, mode, effort, time=90.0, **kw):
    base = dict(person=person, mode=mode, seed=person, balance=0.5, intention="geometric",
                operator_order=KEYS, order=KEYS, accomplished=True, in_order=True,
                execution_time=time, effort=effort, wrong_approaches=0, protective_stops=0,
                faults=0, ticks=100, stiffness=300.0, damping=15.0, plan_time=3.0,
                reaction_delay=0.2, max_force=60.0, noise_std=0.5)
    return RunRecord(**(base | kw))


records_st = st.builds(
    RunRecord,
    person=st.integers(0, 10**6), mode=st.sampled_from(["passive", "guided", "proactive"]),
    seed=st.integers(0, 2**31 - 1), balance=finite, intention=st.sampled_from(["lstm", ""]),
    operator_order=st.permutations(KEYS).map(tuple),
    order=st.lists(st.sampled_from(KEYS), max_size=3, unique=True).map(tuple),
    accomplished=st.booleans(), in_order=st.booleans(), execution_time=finite, effort=finite,
    wrong_approaches=st.integers(0, 999), protective_stops=st.integers(0, 99),
    faults=st.integers(0, 99), ticks=st.integers(0, 10**6), stiffness=finite, damping=finite,
    plan_time=finite, reaction_delay=finite, max_force=finite, noise_std=finite,
    error=st.text(max_size=30), wall_time=finite, cpu_time=finite,
)


@settings(max_examples=25, deadline=None)
@given(st.lists(records_st, max_size=6))
def test_csv_round_trip_is_exact(tmp_path_factory, records):
    path = tmp_path_factory.mktemp("csv") / "runs.csv"
    write_csv(records, path)
    back = read_csv(path)
    assert back == tuple(records)
    # wall and CPU time differ between repetitions: kept out, so a rerun writes the same bytes
    assert all((r.wall_time, r.cpu_time) == (0.0, 0.0) for r in back)
    again = tmp_path_factory.mktemp("csv") / "runs.csv"
    write_csv([dataclasses.replace(r, wall_time=1.5, cpu_time=2.5) for r in records], again)
    assert again.read_bytes() == path.read_bytes()


def test_a_crashed_run_round_trips_with_nan_metrics(tmp_path):
    r = rec(0, "passive", math.nan, time=math.nan, error="RuntimeError: x, \"y\"\nz")
    (back,) = read_csv(write_csv([r], tmp_path / "runs.csv"))
    assert math.isnan(back.effort) and back.error == r.error and not back.ok


def test_wall_time_is_not_part_of_equality():
    assert rec(0, "passive", 1.0, wall_time=1.0) == rec(0, "passive", 1.0, wall_time=2.0)


@pytest.mark.parametrize("text, match", [
    ("", "not a study runs.csv"),
    ("a,b,c\n1,2,3\n", "not a study runs.csv"),
    (",".join(FIELDS) + "\n1,2\n", ":2: expected"),
    (",".join(FIELDS) + "\n" + ",".join(["x"] * len(FIELDS)) + "\n", ":2: field person"),
])
def test_bad_csv_files_name_the_line(tmp_path, text, match):
    p = tmp_path / "runs.csv"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(HrcError, match=match):
        read_csv(p)


def test_missing_csv_is_a_clear_error(tmp_path):
    with pytest.raises(HrcError, match="cannot read"):
        read_csv(tmp_path / "nope.csv")


def sample_records():
    out = []
    for i in range(5):
        out.append(rec(i, "passive", 90.0 + 4 * i, time=93.0 + i))
        out.append(rec(i, "guided", 50.0 + 2 * i, time=90.0 + i, wrong_approaches=1))
        out.append(rec(i, "proactive", 28.0 + i, time=88.0 + i, wrong_approaches=2,
                       in_order=(i != 4)))
    return out


def test_results_table_text():
    modes = ("passive", "guided", "proactive")
    table = results_table(summarize(sample_records(), modes))
    assert table.splitlines() == [
        "| Modality | Overall effort (N·s) | Execution time (s) | Wrong-target approaches "
        "| Protective stops | Order respected | Accomplished |",
        "|---|---|---|---|---|---|---|",
        "| Passive | 98.00 ± 6.32 | 95.00 ± 1.58 | 0.00 ± 0.00 | 0 | 5/5 | 5/5 |",
        "| Guided | 54.00 ± 3.16 | 92.00 ± 1.58 | 1.00 ± 0.00 | 0 | 5/5 | 5/5 |",
        "| Proactive | 30.00 ± 1.58 | 90.00 ± 1.58 | 2.00 ± 0.00 | 0 | 4/5 | 5/5 |",
    ]


def test_markdown_report_has_ratios_and_tests():
    modes = ("passive", "guided", "proactive")
    recs = sample_records()
    md = markdown_report(summarize(recs, modes), paired_tests(recs, modes), "Header.")
    assert md.startswith("Header.\n\n| Modality")
    assert "Effort relative to Passive: Passive 1.00, Guided 0.55, Proactive 0.31." in md
    # 5 people: the p-values are flagged as from too small a sample
    row = "| overall effort | Passive − Guided | 5 | +44.00 N·s | 0 | 0.062 (too few pairs) |"
    assert row in md
    assert "Warning: 5 pairs per test is too small a sample" in md
    rows = [ln for ln in md.splitlines() if ln.startswith("|")]
    assert len(rows) == (2 + 3) + (2 + 6)  # header + rule + 3 modes; header + rule + 6 tests


def test_format_p_and_paper_table():
    assert format_p(0.0004) == "< 0.001"
    assert format_p(0.04567) == "0.046"
    assert format_p(math.nan) == "–"
    assert "| Passive | 97.35 ± 26.48 | 93.33 ± 9.60 |" in paper_table()


def test_box_plot_writes_a_png(tmp_path):
    out = box_plot(sample_records(), ("passive", "guided", "proactive"), "effort",
                   tmp_path / "effort.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError):
        box_plot(sample_records(), ("passive",), "nonsense", tmp_path / "x.png")


def write_trace(path, n=50):
    with path.open("w", encoding="utf-8") as fh:
        for k in range(n):
            rec_ = {
                "time": k * 0.01, "human_force": [3.0, 4.0, 0.0],
                "nodes": {"tapping": {"mu": 1.0},
                          "tapping/tappingTask(1)/approach(1)": {"mu": 0.5 + k / n},
                          "tapping/tappingTask(2)/approach(2)": {"mu": 1.5 - k / n}},
                "winners": {"arm": "tapping/tappingTask(1)/approach(1)" if k > 10 else None},
            }
            fh.write(json.dumps(rec_) + "\n")


def test_trace_reading_plotting_and_csv(tmp_path):
    write_trace(tmp_path / "t.jsonl")
    s = read_trace(tmp_path / "t.jsonl")
    assert s.time.size == 50 and s.force[0] == pytest.approx(5.0)
    assert sorted(s.activation) == ["approach(1)", "approach(2)"]
    assert s.winner[0] == "" and s.winner[-1] == "approach(1)"
    png = trace_plot({"proactive": s, "passive": s}, tmp_path / "traces.png")
    assert png.read_bytes()[:4] == b"\x89PNG"
    csv_path = write_trace_csv({"proactive": s}, tmp_path / "traces.csv")
    lines = csv_path.read_text(encoding="utf-8").splitlines()
    assert lines[0] == "mode,time,force,winner,approach(1),approach(2)"
    assert len(lines) == 51 and lines[1].startswith("proactive,0.0,5.0000,,0.50000,1.50000")


def test_malformed_trace_names_the_line(tmp_path):
    p = tmp_path / "bad.jsonl"
    p.write_text('{"time": 0.0}\nnot json\n', encoding="utf-8")
    with pytest.raises(HrcError, match=r"bad\.jsonl:2"):
        read_trace(p)
    with pytest.raises(HrcError, match="cannot read"):
        read_trace(tmp_path / "missing.jsonl")


def test_traces_show_every_moving_behavior_whatever_its_name(tmp_path):
    path = tmp_path / "renamed.jsonl"
    with path.open("w", encoding="utf-8") as fh:
        for k in range(10):
            fh.write(json.dumps({
                "time": k * 0.01, "human_force": [0.0, 0.0, 1.0],
                "nodes": {"t": {"mu": 1.0, "competing": False},
                          "t/job(1)/goThere(1)": {"mu": 0.2, "competing": True},
                          "t/job(1)/poke(1)": {"mu": 0.1, "competing": k > 5},
                          "t/job(1)/watch(1)": {"mu": 0.3, "competing": False}},
                "winners": {"arm": "t/job(1)/goThere(1)"},
            }) + "\n")
    assert sorted(read_trace(path).activation) == ["goThere(1)", "poke(1)"]
    chosen = read_trace(path, ["t/job(1)/watch(1)"])
    assert list(chosen.activation) == ["watch(1)"]
    csv_path = write_trace_csv({"guided": read_trace(path)}, tmp_path / "r.csv")
    assert csv_path.read_text(encoding="utf-8").splitlines()[0] == (
        "mode,time,force,winner,goThere(1),poke(1)")


def test_the_moving_behaviors_of_a_task_come_from_its_primitives():
    from hrcdsl.executive import Executive
    from hrcdsl.executive.programs import tapping_program
    from hrcdsl.executive.structure import moving_behaviors

    names = {i.rsplit("/", 1)[-1] for i in moving_behaviors(Executive(tapping_program()).views())}
    assert names == {f"approach({i})" for i in range(1, 6)} | {
        f"executeTapping({i})" for i in range(1, 6)}

# -- issue 12: wording and plot legibility --


def test_one_person_has_no_spread_and_six_have_no_warning():
    from hrcdsl.study.stats import MeanStd

    assert MeanStd.of([97.35]).format() == "97.35 (n = 1)"
    modes = ("passive", "guided")
    recs = [rec(i, m, 90.0 + 7 * i - (40 if m == "guided" else 0) + i * i)
            for i in range(6) for m in modes]
    md = markdown_report(summarize(recs, modes), paired_tests(recs, modes))
    assert "Warning" not in md and "too few pairs" not in md


def test_box_plot_legend_names_median_and_mean():
    from hrcdsl.study.plots import box_figure

    fig = box_figure(sample_records(), ("passive", "guided", "proactive"), "effort")
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[:2] == ["median", "mean"]
    one = box_figure(sample_records()[:3], ("passive", "guided", "proactive"), "effort")
    assert "(1 person)" in one.axes[0].get_title()


def test_trace_plot_shares_axes_and_legend_stays_off_the_curves(tmp_path):
    from hrcdsl.study.plots import TraceSeries, trace_figure

    write_trace(tmp_path / "t.jsonl")
    s = read_trace(tmp_path / "t.jsonl")
    longer = TraceSeries(s.time * 3, s.force * 4, {k: v * 2 for k, v in s.activation.items()},
                         s.winner)
    fig = trace_figure({"passive": s, "proactive": longer})
    fig.canvas.draw()
    force_axes, mu_axes = fig.axes[0::2], fig.axes[1::2]
    assert force_axes[0].get_ylim() == force_axes[1].get_ylim()
    assert mu_axes[0].get_ylim() == mu_axes[1].get_ylim()
    assert mu_axes[0].get_xlim() == mu_axes[1].get_xlim() == force_axes[0].get_xlim()
    renderer = fig.canvas.get_renderer()
    for ax in mu_axes:
        legend_box = ax.get_legend().get_window_extent(renderer)
        assert not legend_box.overlaps(ax.get_window_extent(renderer))
