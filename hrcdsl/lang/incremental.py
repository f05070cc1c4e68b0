"""Incremental re-checking: what the language server does after each edit (docs/editors.md).

:class:`CheckCache` gives exactly :func:`hrcdsl.lang.check_source`'s result for
a file's new text while redoing as little as it can prove it may skip:

1. **Whole results by text.** The last few results are kept under their root
   file's text; a text seen before (an edit undone, an error typed and fixed)
   returns its result again, after reading every included file once more and
   finding it unchanged. Programs with inputs the check reads besides their
   files (``plugin`` lines, plugin behaviors, a ``robot "file.toml"``) are not
   kept.
2. **Parsing** goes through the :class:`~hrcdsl.lang.parser.ParseCache`:
   only the edited top-level declarations are parsed again; every other
   declaration is the *same object* as in the previous check. An edit that
   keeps the number of lines is answered by :func:`_spliced`: the previous
   text's chunks before and after the edited lines are kept as they are (no
   cutting, hashing or lookup per chunk); only those around the edit are cut
   again and parsed.
3. **Pass 2 of the checker per declaration.** The checker's second pass
   (``Checker._check_decl``: names, arity, types of one declaration) reads
   the declaration and the tables pass 1 built, and writes only diagnostics,
   references, used parameters, task edges and listed names. Its outputs are
   recorded per declaration, and reused when the declaration is the same
   object as before and the *environment* is unchanged: the same declarations
   in the same order, where a schema or behavior may have a new body as long
   as its head (value and span) and kind are the same. Any other change (a
   declaration added, removed, renamed, moved to another line; a target,
   variable, define, parameter... edited) re-checks every declaration, as
   from scratch. A declaration whose pass 2 changes the tables (a plugin
   behavior loading an entry point) is never reused. Each re-checked
   declaration runs alone on a copy of the checker (the same tables, empty
   outputs), and its outputs are merged in declaration order, so the merged
   state is the one the sequential pass builds.
4. **The robot workspace check** (E504 for every target, the costliest of the
   global checks) is reused with pass 2, while the robot's config file has the
   same size, inode and modification time.
5. **The ground expansion from the root** (``compiler.expand``) reuses the
   previous expansion's grounded task instances while pass 2 may be reused
   (the same tables): an instance is taken again when its term chooses the
   same clause object (so an unchanged body) and starts from the same
   condition budget; only the instances of edited clauses are grounded anew.
   When each of those grounds to an instance that adds the same to the usage
   (world keys read, subtasks, target, resources, effects), reads the same
   parameters and leaves the same budget, the previous expansion is taken,
   patched (:func:`_patched`, no walk); otherwise the breadth-first walk runs
   with each reused instance's usage kept (:func:`_walk`), and ``expand``
   itself when the walk meets anything to report. The usage warnings run.
6. **Pass 1 and the clause patterns** (collecting the declarations into the
   tables; ``_clauses``: E206, W606) are replayed: when the environment is the
   same and every declaration but re-parsed schemas and behaviors is the same
   object, the checker's state after ``_clauses`` of the previous check is
   restored (its containers copied two levels down), the new schema and
   behavior objects put in place of the old ones in the tables and everything
   kept by clause id re-keyed (head patterns, shadowed clauses, the clauses
   ``_clauses`` kept for pass 2). Programs with ``plugin`` lines always run pass 1.

The postcondition warnings (W607) are reused while the tables are the same and
every schema head and postcondition and every behavior's effects are unchanged.
The 'did you mean' name indexes and the termination check (E306: reused
while the task edges are the same in the same order; skipped while the last
check found no cycle and no task whose edges changed reaches itself) are kept
too. The root check, the breadth-first walk of the expansion and the
warnings after it run in full every time.
``tests/lang/test_incremental.py`` checks that random edit sequences give
the diagnostics, symbols, declarations (with spans) and grounded instances of
a fresh check after every edit.

A line break typed or deleted still re-checks everything: spans are absolute,
so every declaration below it is parsed again and is a new object, and the
tables (which hold declarations and spans) differ.
"""

from __future__ import annotations

import copy
import importlib.resources
import itertools
import os
import threading
from bisect import bisect_left, bisect_right
from collections import OrderedDict, deque
from collections.abc import Callable, Sequence, Sized
from dataclasses import dataclass, field

from hrcdsl.diagnostics import Diagnostic, Span
from hrcdsl.lang import CheckResult, _checked, ast
from hrcdsl.lang.checker import Checker, RefRecord
from hrcdsl.lang.compiler import (
    MAX_EXPANSION_DEPTH,
    MAX_INSTANCES,
    CompiledLibrary,
    Expansion,
    GroundError,
    _GInst,
    _plugin_keys,
    expand,
)
from hrcdsl.lang.loader import load_program, read_disk
from hrcdsl.lang.parser import (
    _ITEM_START,
    MAX_FILE_CHARS,
    ParseCache,
    _parse_chunk,
    gc_paused,
)
from hrcdsl.lang.report import Reporter
from hrcdsl.lang.suggest import NameIndex
from hrcdsl.lang.tables import GVal, Tables, TaskDecl
from hrcdsl.ltm import PluginPrimitive, Term, expr_deps
from hrcdsl.robotmodel import Workspace, robot_file_path

Key = tuple[str, int]


@dataclass(frozen=True, slots=True)
class _Pass2:
    """The outputs of pass 2 for one declaration (what it adds to the checker's state)."""

    decl: ast.Decl
    diags: tuple[Diagnostic, ...]
    refs: tuple[RefRecord, ...]
    used_params: frozenset[str]
    used_vars: frozenset[str]
    edges: tuple[tuple[Key, tuple[tuple[Key, Span], ...]], ...]
    listed: frozenset[str]


@dataclass
class _Memo:
    """Pass-2 outputs of the latest check of one root file, and the declarations they saw."""

    decls: list[ast.Decl] = field(default_factory=list)
    flags: tuple[object, ...] = ()
    records: dict[int, _Pass2] = field(default_factory=dict)
    robot: _Robot | None = None
    instances: dict[Term, _Ground] = field(default_factory=dict)
    after_pass1: _Snapshot | None = None
    """The checker's state after pass 1 and the clause patterns of :attr:`decls` (none for
    programs with plugins)."""
    name_indexes: dict[str, NameIndex] = field(default_factory=dict)
    """The checker's 'did you mean' indexes (a function of the tables)."""
    termination: tuple[list[tuple[Key, list[tuple[Key, Span]]]], tuple[Diagnostic, ...]] | None = (
        None
    )
    """The task edges of the last termination check (E306) and what it reported."""
    uses: dict[int, _Uses] = field(default_factory=dict)
    """What each instance of the last expansion adds to its usage, by ``id()`` of the
    instance (:func:`_expand`)."""
    walked: _Walked | None = None
    """The last expansion, when it found nothing to report (:func:`_patched`)."""
    postconditions: _Post | None = None
    """The declarations the last W607 check read, and what it reported."""


_INPUTS = frozenset({"modules", "suggest", "external_writes"})
"""Checker attributes set from its arguments: never restored from another check."""
_OWN = frozenset({"_memo", "_stats", "_reuse", "_fresh", "_robot_kept", "_decls", "_replay",
                  "_after_pass1", "_pending", "_reused", "_sizes"})


def _nested(v: object) -> bool:
    """Whether ``v`` is a dict with containers among its values."""
    return isinstance(v, dict) and any(isinstance(x, list | dict | set) for x in v.values())


def _copied(v: object, nested: bool) -> object:
    """``v`` with its own containers two levels down (the later passes change some in place:
    ``_clauses`` drops duplicate clauses from ``t.tasks``' lists); ``nested``: whether ``v``
    is a dict with containers among its values (:func:`_nested`, found once per snapshot).
    """
    if isinstance(v, Reporter):
        assert not v.is_quiet
        rep = Reporter()
        rep.diags = list(v.diags)
        return rep
    if isinstance(v, dict):
        if not nested:
            return v.copy()
        return {k: x.copy() if isinstance(x, list | dict | set) else x for k, x in v.items()}
    if isinstance(v, list | set):
        return v.copy()
    return v


_Snapshot = tuple[dict[str, object], dict[str, object], frozenset[str]]
"""The checker's attributes but ``t``, the fields of its tables, and the names of those
that are dicts holding containers (``"t."`` and the field name for a table's)."""


def _snapshot(c: Checker) -> _Snapshot:
    """The checker's state (after pass 1), copied so that later passes leave it alone."""
    attrs = {k: v for k, v in vars(c).items() if k not in _INPUTS and k not in _OWN and k != "t"}
    fields = {f: getattr(c.t, f) for f in c.t.__dataclass_fields__}
    nested = frozenset(
        [k for k, v in attrs.items() if _nested(v)]
        + ["t." + f for f, v in fields.items() if _nested(v)]
    )
    state: _Snapshot = ({}, {}, nested)
    _fill(state, attrs, fields)
    return state


def _fill(state: _Snapshot, attrs: dict[str, object], fields: dict[str, object]) -> None:
    nested = state[2]
    state[0].update({k: _copied(v, k in nested) for k, v in attrs.items()})
    state[1].update({f: _copied(v, "t." + f in nested) for f, v in fields.items()})


def _restore(c: Checker, state: _Snapshot) -> None:
    nested = state[2]
    for k, v in state[0].items():
        setattr(c, k, _copied(v, k in nested))
    t = copy.copy(c.t)
    for f, v in state[1].items():
        setattr(t, f, _copied(v, "t." + f in nested))
    c.t = t


@dataclass(frozen=True, slots=True)
class _Robot:
    """The robot check's outputs (E207, W605, E504) and the robot file they were read from."""

    file: tuple[object, ...]
    diags: tuple[Diagnostic, ...]
    workspace: Workspace | None


def _robot_file(decl: ast.RobotDecl) -> tuple[object, ...] | None:
    """Path, size, inode and modification time of the robot config ``decl`` reads.

    ``None`` when there is none to find (nothing is kept then).
    """
    name = decl.name.name
    path = (
        robot_file_path(name, decl.span.file)
        if decl.file
        else str(importlib.resources.files("hrcdsl") / "robots" / f"{name}.toml")
    )
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return (path, st.st_size, st.st_ino, st.st_mtime_ns)


def _is_task(d: ast.Decl) -> bool:
    return isinstance(d, ast.SchemaDecl) or (isinstance(d, ast.BehaviorDecl) and not d.plugin)


def _same_environment(old: Sequence[ast.Decl], new: Sequence[ast.Decl]) -> bool:
    """Whether pass 1 built the same tables for ``new`` as for ``old``, as pass 2 reads them.

    Declarations are the same when they are the same object (the parse cache
    hands back the same objects for unchanged text) or equal with every span;
    a schema or behavior with a new body counts as the same when its kind and
    head (with spans) are.
    """
    if len(old) != len(new):
        return False
    for a, b in zip(old, new, strict=True):
        if a is b:
            continue
        if _is_task(a) and _is_task(b) and type(a) is type(b):
            if not _identical(a.head, b.head):  # type: ignore[union-attr]
                return False
        elif not _identical(a, b):
            return False
    return True


def _identical(a: object, b: object) -> bool:
    """Equal AST values *and* spans (``==`` on AST nodes ignores spans)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, tuple):
        assert isinstance(b, tuple)
        return len(a) == len(b) and all(_identical(x, y) for x, y in zip(a, b, strict=True))
    names = getattr(type(a), "__dataclass_fields__", None)
    if names is None or isinstance(a, Span):
        return a == b
    return all(_identical(getattr(a, n), getattr(b, n)) for n in names)


@dataclass(frozen=True, slots=True)
class _Post:
    """The inputs of one W607 check (:mod:`hrcdsl.lang.postconditions`) and its findings."""

    decls: tuple[ast.Decl, ...]
    writes: frozenset[str]
    external: frozenset[str]
    diags: tuple[Diagnostic, ...]


def _same_postconditions(old: Sequence[ast.Decl], new: Sequence[ast.Decl]) -> bool:
    """Whether the W607 check reads the same from ``new`` as from ``old`` (same tables):
    the same schema heads and postconditions and behavior effects, with spans, in order.
    """
    if len(old) != len(new):
        return False
    for a, b in zip(old, new, strict=True):
        if a is b:
            continue
        if type(a) is not type(b):
            return False
        if isinstance(a, ast.SchemaDecl):
            assert isinstance(b, ast.SchemaDecl)
            if not (_identical(a.head, b.head) and _identical(a.postcondition, b.postcondition)):
                return False
        elif isinstance(a, ast.BehaviorDecl):
            assert isinstance(b, ast.BehaviorDecl)
            if not _identical(a.effects, b.effects):
                return False
        elif not _identical(a, b):
            return False
    return True


def _table_sizes(c: Checker, last: _Sizes | None = None) -> _Sizes:
    """A cheap fingerprint of the tables: every field's object and the sizes of those
    that are containers (found again only when a field holds another object than in
    ``last``).
    """
    values = vars(c.t).values()
    ids = tuple(map(id, values))
    if last is not None and last[0] == ids:
        containers = last[2]
    else:
        containers = [v for v in values if isinstance(v, dict | list | set)]
    return ids, tuple(map(len, containers)), containers


_Sizes = tuple[tuple[int, ...], tuple[int, ...], list[Sized]]


class _ReusingChecker(Checker):
    """The checker with pass 2 memoised per declaration (see the module docstring)."""

    def __init__(
        self, modules: Sequence[ast.Module], *, suggest: bool = True, memo: _Memo,
        stats: CheckStats,
    ) -> None:
        super().__init__(modules, suggest=suggest)
        self._memo = memo
        self._stats = stats
        self._reuse: bool | None = None
        self._fresh: dict[int, _Pass2] = {}
        self._robot_kept: _Robot | None = None
        self._decls = [d for m in modules for d in m.items]
        self._replay: bool | None = None
        self._after_pass1: _Snapshot | None = None
        self._pending: list[_Pass2] = []
        self._reused = 0
        self._sizes: _Sizes | None = None
        """:func:`_table_sizes` after the last declaration :meth:`_alone` checked."""

    def run(self) -> None:
        """:meth:`Checker.run`, then keep this check's pass-2 records for the next one."""
        super().run()
        self._merged()
        self._memo.decls = self._decls
        self._memo.after_pass1 = self._after_pass1
        self._memo.flags = self._flags()
        self._memo.records = self._fresh
        self._memo.robot = self._robot_kept
        self._memo.name_indexes = dict(self._indexes)
        if not self._reuse:  # the instances kept were grounded with other tables
            self._memo.instances = {}
            self._memo.uses = {}
            self._memo.walked = None
            self._memo.postconditions = None

    def postcondition_warnings(self) -> list[Diagnostic]:
        """W607, reused while the tables are the same and every schema's head and
        postcondition and every behavior's effects are unchanged (with spans).
        """
        decls = [d for m in self.modules for d in m.items]
        writes = frozenset(w.name for s in self.t.sensors for w in s.signature.writes) | {
            w.name for p in self.t.plugins.values() for w in p.signature.effects
        }
        kept = self._memo.postconditions
        if (
            self._reuse
            and kept is not None
            and kept.writes == writes
            and kept.external == self.external_writes
            and _same_postconditions(kept.decls, decls)
        ):
            self._stats.postconditions_reused += 1
            diags = list(kept.diags)
        else:
            diags = super().postcondition_warnings()
        self._memo.postconditions = _Post(
            tuple(decls), writes, frozenset(self.external_writes), tuple(diags)
        )
        return diags

    def _collect(self, d: ast.Decl) -> None:
        """Pass 1, unless the state it and ``_clauses`` left last time can be restored."""
        if self._replay is None:
            memo = self._memo
            self._replay = (
                memo.after_pass1 is not None
                and memo.flags[:2] == self._flags()[:2]
                and not any(isinstance(x, ast.PluginDecl) for x in self._decls)
                and _same_environment(memo.decls, self._decls)
                # the tables refer to declarations: every one not re-parsed is the same object
                and all(
                    a is b or _is_task(b)
                    for a, b in zip(memo.decls, self._decls, strict=True)
                )
            )
            self._stats.pass1_replayed += self._replay
        if not self._replay:
            super()._collect(d)

    def _sensor_writes(self) -> None:
        if not self._replay:  # replayed: its findings are in the restored state
            super()._sensor_writes()

    def _clauses(self) -> None:
        """Head patterns (E206, W606), or the state pass 1 and this left last time, restored."""
        if not self._replay:
            super()._clauses()
            if not any(isinstance(x, ast.PluginDecl) for x in self._decls):
                self._after_pass1 = _snapshot(self)
            return
        kept = self._memo.after_pass1
        assert kept is not None
        # a schema or behavior with a new body is the new object in the tables, its
        # patterns under its new id (the kept state is patched: it always holds the
        # objects of the latest check)
        tasks, patterns, shadowed = kept[1]["tasks"], kept[1]["patterns"], kept[1]["shadowed"]
        assert isinstance(tasks, dict) and isinstance(patterns, dict)
        assert isinstance(shadowed, set)
        kept_ids = kept[0]["_kept"]  # the clauses _clauses kept (pass 2 checks only these)
        assert isinstance(kept_ids, set)
        for old, new in zip(self._memo.decls, self._decls, strict=True):
            if old is not new:
                assert isinstance(new, ast.SchemaDecl | ast.BehaviorDecl)  # by _collect
                key = (new.head.name, new.head.arity)
                if key in tasks:
                    tasks[key] = [new if c is old else c for c in tasks[key]]
                if id(old) in patterns:
                    patterns[id(new)] = patterns.pop(id(old))
                if id(old) in shadowed:
                    shadowed.discard(id(old))
                    shadowed.add(id(new))
                if id(old) in kept_ids:
                    kept_ids.discard(id(old))
                    kept_ids.add(id(new))
        _restore(self, kept)
        self._after_pass1 = kept

    def _termination(self) -> None:
        """E306 (schema cycles): reused while the task edges are the same, in the same order;
        skipped while the last check found no cycle and no changed task reaches itself.
        """
        self._merged()  # pass 2 is over (run() calls this next)
        edges = [(k, list(v)) for k, v in self._task_edges.items()]
        kept = self._memo.termination
        if self._reuse and kept is not None:
            if kept[0] == edges:
                self.rep.diags.extend(kept[1])
                return
            if not kept[1] and not self._new_cycle(dict(kept[0])):
                self._memo.termination = (edges, ())
                return
        n = len(self.rep.diags)
        super()._termination()
        self._memo.termination = (edges, tuple(self.rep.diags[n:]))

    def _new_cycle(self, old: dict[Key, list[tuple[Key, Span]]]) -> bool:
        """Whether a task whose edges changed since the acyclic ``old`` graph reaches itself.

        A cycle of the new graph uses an edge the old one lacks, and so passes through
        the task that edge leaves: searching from each changed task finds every cycle.
        """
        edges = self._task_edges
        changed = [k for k in edges.keys() | old.keys() if edges.get(k, []) != old.get(k, [])]
        for start in changed:
            seen: set[Key] = set()
            stack = [e for e, _ in edges.get(start, [])]
            while stack:
                k = stack.pop()
                if k == start:
                    return True
                if k not in seen:
                    seen.add(k)
                    stack.extend(e for e, _ in edges.get(k, []))
        return False

    def _find_root(self, decls: Sequence[ast.Decl]) -> None:
        self._merged()
        super()._find_root(decls)

    def _robot(self) -> None:
        """The robot check, reused while the declarations and the robot's file are unchanged."""
        self._merged()
        decl = self.t.robot
        file = _robot_file(decl) if decl is not None else None
        kept = self._memo.robot
        if file is not None and self._reuse and kept is not None and kept.file == file:
            self._stats.robot_reused += 1
            self.rep.diags.extend(kept.diags)
            self.t.workspace = kept.workspace
            self._robot_kept = kept
            return
        n = len(self.rep.diags)
        super()._robot()
        if file is not None:
            self._robot_kept = _Robot(file, tuple(self.rep.diags[n:]), self.t.workspace)

    def _flags(self) -> tuple[object, ...]:
        return (self.suggest, self.external_writes, self._plugin_failed)

    def _check_decl(self, d: ast.Decl) -> None:
        """Pass 2 of ``d``, or its record from the last check; the records are merged
        into the checker's state, in declaration order, by :meth:`_merged` (pass 2 of
        one declaration reads none of what another's wrote: each runs on its own copy).
        """
        if self._reuse is None:  # first call: pass 1 is done, the environment is known
            memo = self._memo
            decls = [x for m in self.modules for x in m.items]
            self._reuse = memo.flags == self._flags() and _same_environment(memo.decls, decls)
            self._stats.environment_kept += self._reuse
            if self._reuse:  # the same tables: the same name indexes
                for kind, index in memo.name_indexes.items():
                    self._indexes.setdefault(kind, index)
        rec = self._memo.records.get(id(d)) if self._reuse else None
        if rec is not None and rec.decl is d:
            self._reused += 1
        else:
            self._stats.rechecked += 1
            rec, keep = self._alone(d)
            if not keep:
                self._pending.append(rec)
                return
        self._fresh[id(d)] = rec
        self._pending.append(rec)

    def _merged(self) -> None:
        """Merge the pass-2 records of :meth:`_check_decl`, as running each here would have."""
        recs, self._pending = self._pending, []
        self._stats.reused += self._reused
        self._reused = 0
        if not recs:
            return
        diags = [x for r in recs if r.diags for x in r.diags]
        if diags:
            self.rep.diags.extend(diags)
        self.refs.extend([x for r in recs if r.refs for x in r.refs])
        params = [r.used_params for r in recs if r.used_params]
        if params:
            self.used_params.update(*params)
        self._used_vars = set(recs[-1].used_vars)
        edges = self._task_edges
        for r in recs:
            if r.edges:
                for k, v in r.edges:
                    edges.setdefault(k, []).extend(v)
        listed = [r.listed for r in recs if r.listed]
        if listed:
            self._listed_names.update(*listed)

    def _alone(self, d: ast.Decl) -> tuple[_Pass2, bool]:
        """Pass 2 of ``d`` into empty outputs (put back afterwards); whether to keep it."""
        outputs = (
            self.rep, self.refs, self.used_params, self._used_vars, self._task_edges,
            self._listed_names,
        )
        rep = self.rep = Reporter()
        refs: list[RefRecord] = []
        self.refs = refs
        params: set[str] = set()
        self.used_params = params
        self._used_vars = set()
        edges: dict[Key, list[tuple[Key, Span]]] = {}
        self._task_edges = edges
        listed: set[str] = set()
        self._listed_names = listed
        before = self._sizes if self._sizes is not None else _table_sizes(self)
        last = before
        try:
            Checker._check_decl(self, d)
            used_vars = self._used_vars
        finally:
            (
                self.rep, self.refs, self.used_params, self._used_vars, self._task_edges,
                self._listed_names,
            ) = outputs
        self._sizes = _table_sizes(self, last)
        keep = self._sizes[:2] == before[:2] and not (isinstance(d, ast.BehaviorDecl) and d.plugin)
        rec = _Pass2(
            d,
            tuple(rep.diags),
            tuple(refs),
            frozenset(params),
            frozenset(used_vars),
            tuple((k, tuple(v)) for k, v in edges.items()),
            frozenset(listed),
        )
        return rec, keep


@dataclass(frozen=True, slots=True)
class _Ground:
    """One grounded task instance of the expansion, with what building it read and spent."""

    clause: ast.Decl
    inst: _GInst
    used_params: frozenset[str]
    """Every parameter its conditions and arguments read."""
    budget_before: int
    budget_after: int


class _ReusingLibrary(CompiledLibrary):
    """The compiled library with instances grounded by the previous check reused.

    ``seed`` holds the previous expansion's instances; one is taken again when its
    term still chooses the *same clause object* (so its body is unchanged), the
    tables are the same (the caller passes an empty seed otherwise) and the
    condition budget it started from is the same; the expansion-depth bookkeeping
    of :meth:`CompiledLibrary.ground_instance` is done as there.
    """

    def __init__(
        self, tables: Tables, seed: dict[Term, _Ground], stats: CheckStats,
        kept_uses: dict[int, _Uses] | None = None, previous: _Walked | None = None,
        decls: tuple[ast.Decl, ...] = (),
    ) -> None:
        super().__init__(tables)
        self.seed = seed
        self.grounded: dict[Term, _Ground] = {}
        """This expansion's instances (the next check's seed)."""
        self._stats = stats
        self.kept_uses: dict[int, _Uses] = kept_uses if kept_uses is not None else {}
        """The previous expansion's :class:`_Uses` (by instance id; same tables only)."""
        self.uses: dict[int, _Uses] = {}
        """This expansion's (the next check's ``kept_uses``)."""
        self.previous = previous
        """The previous expansion, when it found nothing and had the same tables."""
        self.decls = decls
        """The declarations of this check."""
        self.walked: _Walked | None = None
        """This expansion, when it found nothing (the next check's ``previous``)."""

    def ground_instance(self, term: Term) -> _GInst:
        """:meth:`CompiledLibrary.ground_instance`, reusing a seeded instance when it may.

        With the same tables the clauses of a task are in the same order with the same
        head patterns, so the clause a term matches is at the same place: the seeded
        instance stands when the clause there is still the same object.
        """
        g = self._ground.get(term)
        if g is not None:
            return g
        old = self.seed.get(term)
        if old is not None and old.budget_before == self._budget:
            clauses = self.tables.tasks.get((term.name, len(term.args)), ())
            depth = self._depth.setdefault(term, 0)
            if depth <= MAX_EXPANSION_DEPTH and any(c is old.clause for c in clauses):
                g = old.inst
                for st in g.subtasks:
                    d = self._depth.get(st[0])
                    if d is None or d > depth + 1:
                        self._depth[st[0]] = depth + 1
                self._ground[term] = g
                if old.used_params:
                    self.used_params.update(old.used_params)
                self._budget = old.budget_after
                self.grounded[term] = old
                self._stats.instances_reused += 1
                return g
        return super().ground_instance(term)

    def _build(self, term: Term, clause: TaskDecl, env: dict[str, GVal]) -> _GInst:
        budget = self._budget
        g, params = _built(self, term, clause, env)
        if not (isinstance(clause, ast.BehaviorDecl) and clause.plugin):
            self.grounded[term] = _Ground(clause, g, params, budget, self._budget)
        self._stats.instances_built += 1
        return g


def _built(
    lib: CompiledLibrary, term: Term, clause: TaskDecl, env: dict[str, GVal]
) -> tuple[_GInst, frozenset[str]]:
    """:meth:`CompiledLibrary._build` of ``term``, and the parameters that instance reads
    (all of them, also those read before: a reused instance adds them again).
    """
    union = lib.used_params
    lib.used_params = set()
    try:
        g = CompiledLibrary._build(lib, term, clause, env)
    finally:
        own, lib.used_params = lib.used_params, union
        union.update(own)
    return g, frozenset(own)


@dataclass(frozen=True, slots=True)
class _Uses:
    """What one grounded instance adds to the expansion's usage (the body of
    :func:`~hrcdsl.lang.compiler.expand`'s loop), computed once per instance object.
    """

    inst: _GInst
    task: Key
    keys: tuple[str, ...]
    """The world keys its conditions read, as ``expand`` meets them: its stack of
    pending keys holds the postcondition's on top, then the completion's, then each
    releaser's in order (so: the releasers' in reverse, then completion, then post)."""
    target: str | None
    resources: tuple[str, ...]
    writes: tuple[str, ...]
    subtasks: tuple[Term, ...]


def _uses(g: _GInst) -> _Uses | None:
    """:class:`_Uses` of ``g``; ``None`` for a plugin behavior (not kept)."""
    blocks: list[frozenset[str]] = []
    if g.post is not None:
        blocks.append(expr_deps(g.post.expr))
    target = None
    resources: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()
    if g.behavior is not None:
        prim, tgt, res, completion, effects, _args = g.behavior
        if isinstance(prim, PluginPrimitive):
            return None
        if completion is not None:
            blocks.append(expr_deps(completion.expr))
        target = None if tgt is None else str(tgt)
        resources = tuple(res)
        writes = tuple(e.key for e in effects)
    for _sub, releaser, _w, _span in g.subtasks:
        if releaser is not None:
            blocks.append(expr_deps(releaser.expr))
    keys = tuple(k for b in reversed(blocks) for k in b)
    return _Uses(
        g, (g.term.name, len(g.term.args)), keys, target, resources, writes,
        tuple(st[0] for st in g.subtasks),
    )


class _Found(Exception):
    """The expansion found something to report: :func:`_expand` hands over to ``expand``."""


@dataclass(frozen=True, slots=True)
class _Walked:
    """An expansion that found nothing to report: its library after the walk, its usage,
    and the declarations and root it was made from (what :func:`_patched` starts from).
    """

    lib: _ReusingLibrary
    usage: Expansion
    decls: tuple[ast.Decl, ...]
    root: Term


def _expand(
    lib: _ReusingLibrary, root: Term, root_span: Span | None
) -> tuple[Expansion, list[Diagnostic]]:
    """Exactly :func:`~hrcdsl.lang.compiler.expand` ``(lib, root, root_span)``.

    Three ways, the first that applies: :func:`_patched` (the previous walk with
    only the instances of edited clauses grounded anew, when each grounds to what
    the walk reads from the old one); :func:`_walk` (the same breadth-first walk
    as ``expand``, grounding the same terms in the same order, with what each
    instance adds to the usage taken from the previous expansion's :class:`_Uses`
    while the instance is the same object); ``expand`` itself, when the walk meets
    anything to report (a term no clause matches, a grounding error, too many
    tasks, a plugin behavior), on the library reset to its state before the walk,
    so every diagnostic and its order are ``expand``'s.
    """
    stats = lib._stats
    counts = (stats.instances_reused, stats.instances_built)
    if lib.previous is not None and lib.previous.root == root:
        usage = _patched(lib, lib.previous)
        if usage is not None:
            stats.expansions_patched += 1
            lib.walked = _Walked(lib, usage, lib.decls, root)
            return usage, []
        stats.instances_reused, stats.instances_built = counts
        _reset(lib, lib.previous)
    if not lib.seed:  # nothing to reuse (the tables changed): expand itself is the cheapest
        stats.expansions_full += 1
        usage, diags = expand(lib, root, root_span)
        if not diags and len(lib.grounded) == len(lib._ground):  # every instance kept
            lib.walked = _Walked(lib, usage, lib.decls, root)
        return usage, diags
    try:
        usage = _walk(lib, root)
    except _Found:
        stats.instances_reused, stats.instances_built = counts
        stats.expansions_full += 1
        _reset(lib, None)
        return expand(lib, root, root_span)
    stats.expansions_replayed += 1
    lib.walked = _Walked(lib, usage, lib.decls, root)
    return usage, []


_GIVEN = frozenset({"tables", "pre_ground"})
"""Library fields set by its maker for this check (the tables; what the checker's type
walk grounded already, where the checker does that): neither reset nor taken from the
previous expansion's library."""


def _reset(lib: _ReusingLibrary, previous: _Walked | None) -> None:
    """``lib`` as it was made, before an expansion began."""
    given = {k: v for k, v in vars(lib).items() if k in _GIVEN}
    lib.__init__(  # type: ignore[misc]
        lib.tables, lib.seed, lib._stats, lib.kept_uses, previous, lib.decls
    )
    for k, v in given.items():
        setattr(lib, k, v)


def _patched(lib: _ReusingLibrary, prev: _Walked) -> Expansion | None:
    """The walk of ``prev`` again, with the instances of edited clauses grounded anew;
    ``None`` (``lib`` then needs a reset) unless each of those grounds to an instance
    that adds the same to the usage, leaves the same condition budget and reads the
    same parameters as the one it replaces: then every other instance, the order of
    the walk and its usage are the same as in ``prev`` (the tables are the same, and
    every instance after a re-grounded one starts from the same budget), so ``lib``
    takes ``prev.lib``'s state, patched.
    """
    old_decls, new_decls = prev.decls, lib.decls
    if len(old_decls) != len(new_decls):
        return None
    edited: dict[int, ast.SchemaDecl | ast.BehaviorDecl] = {}
    for a, b in zip(old_decls, new_decls, strict=True):
        if a is not b:
            if not (isinstance(a, ast.SchemaDecl | ast.BehaviorDecl) and _is_task(b)):
                return None
            if not _is_task(a):
                return None
            edited[id(a)] = a
    old = prev.lib
    redo = [(t, g) for t, g in old.grounded.items() if id(g.clause) in edited] if edited else []
    if len(redo) > 64:  # many instances of one edited clause: the walk is as cheap
        return None
    # every field of the old library (caches of the same tables), containers copied
    for name in CompiledLibrary.__dataclass_fields__:
        if name not in _GIVEN:
            v = getattr(old, name)
            setattr(lib, name, v.copy() if isinstance(v, dict | set | list) else v)
    keys = {(d.head.name, d.head.arity) for d in edited.values()}
    for k in keys:  # the clause indexes of edited tasks hold the old clause objects
        lib._clauses.pop(k, None)
    lib.grounded = old.grounded.copy()
    lib.uses = old.uses.copy()
    usage = copy.copy(prev.usage)
    usage.reads = set(prev.usage.reads)
    usage.writes = set(prev.usage.writes)
    usage.targets = set(prev.usage.targets)
    usage.resources = set(prev.usage.resources)
    usage.tasks = set(prev.usage.tasks)
    usage.clauses = set(prev.usage.clauses)
    built = 0
    for term, was in redo:
        lib._budget = was.budget_before
        try:
            clause, env = lib._match(term)
        except KeyError:
            return None
        if lib._depth.get(term, 0) > MAX_EXPANSION_DEPTH:
            return None
        try:
            g, params = _built(lib, term, clause, env)
        except GroundError:
            return None
        built += 1
        now = _Ground(clause, g, params, was.budget_before, lib._budget)
        u = _uses(g)
        w = old.uses.get(id(was.inst)) or _uses(was.inst)
        if (
            u is None
            or w is None
            or params != was.used_params
            or now.budget_after != was.budget_after
            or (u.task, u.keys, u.target, u.resources, u.writes, u.subtasks)
            != (w.task, w.keys, w.target, w.resources, w.writes, w.subtasks)
        ):
            return None
        lib._ground[term] = g
        lib.grounded[term] = now
        lib.uses.pop(id(was.inst), None)
        lib.uses[id(g)] = u
        usage.clauses.discard(id(was.clause))
        usage.clauses.add(g.clause)
    lib._stats.instances_built += built
    lib._stats.instances_reused += len(lib.grounded) - built
    return usage


def _walk(lib: _ReusingLibrary, root: Term) -> Expansion:
    usage = Expansion()
    for sensor in lib.tables.sensors:  # a sensor writes its variables every tick
        usage.writes.update(_plugin_keys(lib.tables, sensor.signature.writes))
    reads, targets, writes = usage.reads, usage.targets, usage.writes
    resources, tasks, clauses = usage.resources, usage.tasks, usage.clauses
    kept = lib.kept_uses
    uses = lib.uses
    queue: deque[Term] = deque([root])
    queued: set[Term] = {root}
    derived_done: set[str] = set()
    ground = lib.ground_instance
    derived = lib.derived_ground
    facts = ("reached(", "inside(", "distance(")
    n = 0
    while queue:
        term = queue.popleft()
        n += 1
        if n > MAX_INSTANCES:
            raise _Found
        try:
            g = ground(term)
        except (KeyError, GroundError):
            raise _Found from None
        u = kept.get(id(g))
        if u is None or u.inst is not g:
            u = _uses(g)
            if u is None:
                raise _Found
        uses[id(g)] = u
        tasks.add(u.task)
        clauses.add(g.clause)
        pending = [k for k in u.keys if k not in derived_done]
        while pending:
            k = pending.pop()
            if k in derived_done:
                continue
            reads.add(k)
            if k.startswith(facts):
                targets.add(k[k.index("(") + 1 : -1])
            try:
                dc = derived(k)
            except GroundError:
                raise _Found from None
            derived_done.add(k)
            if dc is not None:
                pending.extend(expr_deps(dc.expr))
        if u.target is not None:
            targets.add(u.target)
        if u.resources:
            resources.update(u.resources)
        if u.writes:
            writes.update(u.writes)
        for sub in u.subtasks:
            if sub not in queued:
                queued.add(sub)
                queue.append(sub)
    usage.instances = n
    return usage


@dataclass
class CheckStats:
    """Counters of what the re-checks reused (for tests and ``bench/lsp.py``)."""

    checks: int = 0
    results_reused: int = 0
    """Checks answered by a whole result kept under the same text."""
    environment_kept: int = 0
    """Checks whose pass 2 could reuse per-declaration results."""
    reused: int = 0
    """Declarations whose pass 2 was reused."""
    rechecked: int = 0
    """Declarations whose pass 2 ran."""
    robot_reused: int = 0
    """Checks that reused the robot workspace check (E504)."""
    pass1_replayed: int = 0
    """Checks that took pass 1's tables from the previous check instead of collecting."""
    instances_reused: int = 0
    """Task instances of the ground expansion taken from the previous check."""
    instances_built: int = 0
    """Task instances grounded anew."""
    expansions_replayed: int = 0
    """Expansions walked with each instance's usage taken from the previous one."""
    expansions_patched: int = 0
    """Expansions taken from the previous one with edited clauses' instances re-grounded."""
    expansions_full: int = 0
    """Expansions that ran :func:`~hrcdsl.lang.compiler.expand` itself (one had a finding)."""
    postconditions_reused: int = 0
    """Checks that reused the previous W607 findings."""


@dataclass(frozen=True, slots=True)
class _Chunked:
    """A file's text that parsed without error, cut as :class:`ParseCache` cuts it
    (before every line that starts a declaration), with each chunk's declarations.
    """

    text: str
    starts: list[int]
    """Offset of each chunk (the first is 0)."""
    lines: list[int]
    """First line of each chunk."""
    decls: list[tuple[ast.Decl, ...]]


def _chunked(text: str, module: ast.Module) -> _Chunked | None:
    """``text`` cut into chunks, ``module``'s declarations put in theirs; ``None`` when a
    declaration reaches past its chunk (the parser then read the text as a whole).
    """
    starts = [m.start() for m in _ITEM_START.finditer(text)]
    if not starts or starts[0] != 0:
        starts.insert(0, 0)
    starts = [a for a, b in zip(starts, [*starts[1:], len(text) + 1], strict=True) if a < b]
    lines = [1]
    for a, b in itertools.pairwise(starts):
        lines.append(lines[-1] + text.count("\n", a, b))
    decls: list[list[ast.Decl]] = [[] for _ in starts]
    i = 0
    for d in module.items:
        while i + 1 < len(lines) and d.span.line >= lines[i + 1]:
            i += 1
        if i + 1 < len(lines) and d.span.end_line >= lines[i + 1]:
            return None
        decls[i].append(d)
    return _Chunked(text, starts, lines, [tuple(x) for x in decls])


def _common_prefix(a: str, b: str, limit: int) -> int:
    """The length of the longest common prefix of ``a`` and ``b``, at most ``limit``."""
    lo, hi = 0, limit  # a[:lo] == b[:lo]; the answer is at most hi
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if a[lo:mid] == b[lo:mid]:
            lo = mid
        else:
            hi = mid - 1
    return lo


def _common_suffix(a: str, b: str, limit: int) -> int:
    """The length of the longest common suffix of ``a`` and ``b``, at most ``limit``."""
    na, nb = len(a), len(b)
    lo, hi = 0, limit
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if a[na - mid : na - lo] == b[nb - mid : nb - lo]:
            lo = mid
        else:
            hi = mid - 1
    return lo


def _spliced(last: _Chunked, text: str, file: str) -> tuple[ast.Module, _Chunked] | None:
    """:meth:`ParseCache.parse` of ``text``, from the chunks of the file's previous
    text ``last``, for an edit that keeps the number of lines: the chunks before and
    after the edited lines are ``last``'s (the cuts depend only on the line they are
    on); only the chunks around the edit are cut again and parsed (or taken from
    ``last`` when unchanged). ``None`` (parse as usual) when the number of lines
    changes or a chunk does not parse on its own.
    """
    old = last.text
    if len(text) > MAX_FILE_CHARS:
        return None
    p = _common_prefix(old, text, min(len(old), len(text)))
    s = _common_suffix(old, text, min(len(old), len(text)) - p)
    q = len(old) - s  # old[p:q] became text[p:len(text) - s]
    if old.count("\n", p, q) != text.count("\n", p, len(text) - s):
        return None
    delta = len(text) - len(old)
    starts, lines, decls = last.starts, last.lines, last.decls
    line_start = old.rfind("\n", 0, p) + 1
    n = len(starts)
    i0 = bisect_left(starts, line_start) - 1  # chunks [0, i0) end before the edited line
    i0 = max(i0, 0)
    j0 = bisect_right(starts, q)  # chunks [j0, n) start after the edit (and its line break)
    j0 = max(j0, i0)
    m0 = starts[i0]
    m1 = starts[j0] + delta if j0 < n else len(text)
    cuts = [m0, *(m.start() for m in _ITEM_START.finditer(text, m0, m1) if m.start() > m0), m1]
    kept = {(old[a:b], ln): ds for a, b, ln, ds in zip(
        starts[i0:j0], [*starts[i0 + 1 : j0 + 1], len(old)][: j0 - i0], lines[i0:j0],
        decls[i0:j0], strict=True)}
    mid_starts: list[int] = []
    mid_lines: list[int] = []
    mid_decls: list[tuple[ast.Decl, ...]] = []
    line = lines[i0]
    for a, b in itertools.pairwise(cuts):
        if a == b:
            continue
        chunk = text[a:b]
        got = kept.get((chunk, line))
        if got is None:
            got = _parse_chunk(chunk, file, line)
            if got is None:
                return None
        mid_starts.append(a)
        mid_lines.append(line)
        mid_decls.append(got)
        line += chunk.count("\n")
    new = _Chunked(
        text,
        starts[:i0] + mid_starts + [x + delta for x in starts[j0:]],
        lines[:i0] + mid_lines + lines[j0:],
        decls[:i0] + mid_decls + decls[j0:],
    )
    items = tuple(d for ds in new.decls for d in ds)
    return ast.Module(file, items, Span(file, 1, 1, 1, 1)), new


class _SplicingParse(ParseCache):
    """A :class:`ParseCache` (``inner``, which does the parsing) that answers an edit
    keeping the number of lines by :func:`_spliced`: no work per unchanged chunk.
    """

    def __init__(self, inner: ParseCache) -> None:  # no state of its own but _last
        self.inner = inner
        self._last: dict[str, tuple[str, _Chunked | ast.Module]] = {}
        """Per file: the text of its last parse without error, and its chunks (or its
        module, to cut into chunks when an edit of the text comes that may splice)."""
        self.spliced = 0
        """Parses answered by splicing (for tests and benchmarks)."""

    def clear(self, file: str | None = None) -> None:
        """Forget ``file``'s chunks (every file's when ``None``)."""
        self.inner.clear(file)
        if file is None:
            self._last.clear()
        else:
            self._last.pop(file, None)

    def parse(self, text: str, file: str) -> tuple[ast.Module | None, list[Diagnostic]]:
        """Exactly :meth:`ParseCache.parse` ``(text, file)``."""
        last = self._last.pop(file, None)
        if last is not None and last[0] is not text and last[0] != text:
            old, found = last
            if old.count("\n") == text.count("\n"):  # else no splice: not worth cutting
                chunked = found if isinstance(found, _Chunked) else _chunked(old, found)
                got = _spliced(chunked, text, file) if chunked is not None else None
                if got is not None:
                    self.spliced += 1
                    self._last[file] = (text, got[1])
                    return got[0], []
        module, diags = self.inner.parse(text, file)
        if module is not None and not diags:  # cut into chunks when the next text needs it
            self._last[file] = (text, module)
        return module, diags


_Outcome = tuple[str, str]
"""How reading an included file went: ``("text", text)`` or ``("error", repr)``."""


_Kept = tuple[CheckResult, tuple[tuple[str, _Outcome], ...]]
"""A whole result and what reading each included file gave."""


class CheckCache:
    """State kept between checks of the same files, for :meth:`check` (module docstring).

    ``results``: how many whole results to keep (by root file and text).
    Safe to share between threads (checks are serialised).
    """

    def __init__(self, parse_cache: ParseCache | None = None, *, results: int = 3) -> None:
        self.parse_cache = parse_cache if parse_cache is not None else ParseCache()
        self._splicing = _SplicingParse(self.parse_cache)
        self.stats = CheckStats()
        self._keep = results
        self._memos: dict[tuple[str, bool], _Memo] = {}
        """Per root file and ``suggest`` flag (a check with syntax errors runs without
        suggestions: its records must not displace those of the valid text around it)."""
        self._results: OrderedDict[tuple[str, str], _Kept] = OrderedDict()
        self._lock = threading.RLock()

    def clear(self, file: str | None = None) -> None:
        """Forget what was kept for root file ``file`` (for every file when ``None``)."""
        with self._lock:
            self._splicing.clear(file)
            if file is None:
                self._memos.clear()
                self._results.clear()
                return
            for memo_key in [k for k in self._memos if k[0] == file]:
                del self._memos[memo_key]
            for text_key in [k for k in self._results if k[0] == file]:
                del self._results[text_key]

    def check(
        self, text: str, file: str = "<input>", *, read: Callable[[str], str] | None = None
    ) -> CheckResult:
        """Exactly ``check_source(text, file, read=read)``, reusing what earlier checks found."""
        reader = read or read_disk
        with self._lock, gc_paused():
            self.stats.checks += 1
            kept = self._kept(text, file, reader)
            if kept is not None:
                self.stats.results_reused += 1
                return kept
            reads: list[tuple[str, _Outcome]] = []

            def recording(path: str) -> str:
                try:
                    got = reader(path)
                except Exception as exc:
                    reads.append((path, ("error", repr(exc))))
                    raise
                reads.append((path, ("text", got)))
                return got

            loaded = load_program(text, file, recording, cache=self._splicing)
            made: list[_ReusingChecker] = []
            libs: list[_ReusingLibrary] = []

            def make(modules: Sequence[ast.Module], *, suggest: bool = True) -> Checker:
                memo = self._memos.setdefault((file, suggest), _Memo())
                made.append(_ReusingChecker(modules, suggest=suggest, memo=memo, stats=self.stats))
                return made[-1]

            def library(tables: Tables) -> CompiledLibrary:
                checker = made[-1]
                memo = checker._memo
                if checker._reuse:
                    seed, uses, walked = memo.instances, memo.uses, memo.walked
                else:
                    seed, uses, walked = {}, {}, None
                libs.append(
                    _ReusingLibrary(tables, seed, self.stats, uses, walked, tuple(checker._decls))
                )
                return libs[-1]

            def expander(
                lib: CompiledLibrary, root: Term, span: Span | None
            ) -> tuple[Expansion, list[Diagnostic]]:
                assert isinstance(lib, _ReusingLibrary)
                return _expand(lib, root, span)

            result = _checked(loaded, file, make, library, expander)
            if libs:  # the expansion ran: its instances seed the next one
                made[-1]._memo.instances = libs[-1].grounded
                made[-1]._memo.uses = libs[-1].uses
                made[-1]._memo.walked = libs[-1].walked
            if self._keep > 0 and _self_contained(result):
                self._results[(file, text)] = (result, tuple(reads))
                self._results.move_to_end((file, text))
                while len(self._results) > self._keep:
                    self._results.popitem(last=False)
            return result

    def _kept(self, text: str, file: str, read: Callable[[str], str]) -> CheckResult | None:
        got = self._results.get((file, text))
        if got is None:
            return None
        result, reads = got
        for path, outcome in reads:
            try:
                now: _Outcome = ("text", read(path))
            except Exception as exc:
                now = ("error", repr(exc))
            if now != outcome:
                del self._results[(file, text)]
                return None
        self._results.move_to_end((file, text))
        return result


def _self_contained(result: CheckResult) -> bool:
    """Whether the check read nothing but its files (no plugins, no robot TOML file)."""
    if result.plugins:
        return False
    for m in result.modules.values():
        for d in m.items:
            if isinstance(d, ast.PluginDecl) or (isinstance(d, ast.BehaviorDecl) and d.plugin):
                return False
            if isinstance(d, ast.RobotDecl) and d.file:
                return False
    return True
