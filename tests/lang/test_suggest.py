"""'Did you mean' from an index: same as difflib on small sets, bounded on large ones."""

import difflib
import time

from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.lang import check_source
from hrcdsl.lang.checker import Checker
from hrcdsl.lang.parser import parse
from hrcdsl.lang.suggest import CUTOFF, SMALL, NameIndex

names = st.text("abcdefghijklmnopqrstuvwxyz", min_size=3, max_size=12)


@settings(max_examples=80, deadline=None)
@given(st.lists(names, min_size=1, max_size=40), names)
def test_small_sets_suggest_exactly_what_difflib_suggests(cands, query):
    close = difflib.get_close_matches(query, sorted(set(cands)), n=1, cutoff=CUTOFF)
    assert NameIndex(cands).closest(query) == (close[0] if close else None)


BIG = [f"task{i}_{w}" for i in range(3000) for w in ("pick",)] + [
    "approachHole",
    "monitorTapping",
    "executeTapping",
]


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(["approachHole", "monitorTapping", "executeTapping"]), st.data())
def test_a_one_letter_slip_is_found_in_a_large_set(word, data):
    i = data.draw(st.integers(0, len(word) - 1))
    how = data.draw(st.sampled_from(["drop", "swap", "double"]))
    if how == "drop":
        typo = word[:i] + word[i + 1 :]
    elif how == "double":
        typo = word[:i] + word[i] + word[i:]
    else:
        j = min(i + 1, len(word) - 1)
        typo = word[:i] + word[j] + word[i + 1 : j] + word[i] + word[j + 1 :]
    index = NameIndex(BIG)
    assert len(index.names) > SMALL
    got = index.closest(typo)
    if typo != word:
        assert got == word


def test_work_per_query_is_bounded():
    small = NameIndex([f"name{i}" for i in range(1_000)])
    large = NameIndex([f"name{i}" for i in range(100_000)])
    small.closest("nmae12")
    large.closest("nmae12")  # build the indexes outside the timing

    def per_query(ix: NameIndex) -> float:
        t0 = time.process_time()
        for k in range(200):
            ix.closest(f"zzqq{k}")
        return time.process_time() - t0

    assert per_query(large) < 10 * per_query(small) + 0.2


def test_no_suggestions_are_computed_when_only_syntax_errors_are_shown():
    src = "var done = false\nschema(s, [(aproach, true)], done).\nbehavior approach monitor\n"
    module, _ = parse(src, "s.hrc")
    quiet = Checker([module], suggest=False)
    quiet.run()
    loud = Checker([module])
    loud.run()
    assert "did you mean 'approach'" in loud.diags[0].message
    assert "did you mean" not in quiet.diags[0].message
    broken = src + "schema(x, [(y, true)] done).\n"
    assert [d.code for d in check_source(broken, "s.hrc").diagnostics] == ["E100"]
