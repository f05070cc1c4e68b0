from pathlib import Path

from hrcdsl.lang import Reference, Symbol, check_file, check_source

ROOT = Path(__file__).resolve().parents[2]


def test_definitions_and_hover_details():
    r = check_file(ROOT / "examples" / "tapping.hrc")
    syms = r.symbols
    (task,) = syms.lookup("schema", "tappingTask", 1)
    assert task.detail.startswith("schema tappingTask(ID)\n")
    assert "approach(ID) released by tool == tap and not busy" in task.detail
    assert task.detail.endswith("postcondition: tapped(ID)")
    assert task.span.line == task.decl_span.line and task.decl_span.end_line > task.span.line
    holes = syms.lookup("target", "hole", 1)
    assert len(holes) == 5
    assert "at (0.5, -0.25, 0.2) m, radius 0.02 m, area 0.06 m" in holes[0].detail
    (tapped,) = syms.lookup("variable", "tapped", 1)
    assert "var tapped(1..5) = false" in tapped.detail and "bool" in tapped.detail
    kinds = {s.kind for s in syms.definitions}
    assert kinds == {"schema", "behavior", "target", "variable", "resource", "derived", "param"}
    # a symbol of an included file lives in that file
    (mon,) = syms.lookup("behavior", "monitorWp", 0)
    assert mon.span.file.endswith("monitors.hrc")


def test_at_and_references():
    src = (
        "target hole(1) at (0.5, 0, 0.2) radius 0.02\n"
        "target hole(2) at (0.5, 0.2, 0.2) radius 0.02\n"
        "resource arm\n"
        "var done(1..2) = false\n"
        "schema(main, [(go(1), reached(hole(2))), (go(2), true)], done(1)).\n"
        "behavior go(I) reach hole(I) on arm then done(I) := true\n"
    )
    r = check_source(src, "s.hrc")
    assert r.ok, r.diagnostics
    ref = r.symbols.at("s.hrc", 5, 17)  # 'go' in go(1)
    assert isinstance(ref, Reference) and ref.kind == "behavior" and ref.name == "go"
    assert ref.definition is not None and ref.definition.span.line == 6
    ref = r.symbols.at("s.hrc", 5, 32)  # 'hole' in reached(hole(2)): resolves to hole(2)
    assert isinstance(ref, Reference) and ref.definition.span.line == 2
    d = r.symbols.at("s.hrc", 6, 10)  # the definition name itself
    assert isinstance(d, Symbol) and d.kind == "behavior"
    assert [x.span.line for x in r.symbols.references_to(d)] == [5, 5]
    arm = r.symbols.lookup("resource", "arm", 0)[0]
    assert [x.span.line for x in r.symbols.references_to(arm)] == [6]
    assert r.symbols.at("s.hrc", 3, 1) is None  # the keyword 'resource'
    assert r.symbols.at("other.hrc", 5, 17) is None


def test_index_exists_with_errors():
    r = check_source("var x = 1\nschema(main, [(nope, x > 0)], true).\n", "e.hrc")
    assert not r.ok
    ref = r.symbols.at("e.hrc", 2, 22)
    assert isinstance(ref, Reference) and ref.kind == "variable" and ref.definition.name == "x"
    assert r.symbols.lookup("schema", "main", 0)
