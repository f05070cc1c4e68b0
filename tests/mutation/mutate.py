"""Mutation testing of the modules that implement the paper's semantics (issue 20, item 3).

The mutants are cosmic-ray's (its operators and its parso-based mutation, so a
mutant is exactly what ``cosmic-ray apply`` would write); the running is ours,
to fit this suite: the modules and their fast tests come from
``tests/mutation/modules.toml``, every mutant is written into a scratch copy of
the repository (the working tree is never touched), and each test run is a
fork of one interpreter that has numpy, pytest and hypothesis imported
already (about a second a mutant instead of three). Hypothesis runs
derandomized without its example database, so a mutant's verdict does not
depend on the runs before it.

A mutant is *killed* when its tests fail (or time out, or it does not import),
*survived* when they pass. Mutants that change only annotations or docstrings
are recognised by comparing ASTs and left out (they cannot change behaviour
under ``from __future__ import annotations``). Survivors found equivalent by
review are listed in ``tests/mutation/equivalent.toml`` (and docs/testing.md)
with the reason; ``--check`` fails on any other survivor.

    python tests/mutation/mutate.py                      # everything (make mutation)
    python tests/mutation/mutate.py --sample 40 --seed 20 --check   # make test
    python tests/mutation/mutate.py --module hrcdsl/intention/rule.py --json out.json
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import random
import re
import shutil
import sys
import tempfile
import time
import tomllib
from dataclasses import asdict, dataclass, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
CONFIG = HERE / "modules.toml"
EQUIVALENT = HERE / "equivalent.toml"
_IGNORE = shutil.ignore_patterns(
    ".git", ".venv", "__pycache__", "*.pyc", ".mypy_cache", ".ruff_cache", ".hypothesis",
    "build", "*.egg-info", "mutants", "htmlcov", ".pytest_cache",
)


@dataclass(frozen=True)
class Module:
    path: str
    tests: tuple[str, ...]
    only: tuple[str, ...] | None


@dataclass(frozen=True)
class Mutant:
    """One mutation: cosmic-ray operator ``operator`` at its ``occurrence``-th position."""

    path: str
    operator: str
    occurrence: int
    line: int
    definition: str
    before: str
    after: str

    @property
    def key(self) -> str:
        return f"{self.path}:{self.line} {self.operator.removeprefix('core/')}#{self.occurrence}"


@dataclass
class Result:
    mutant: Mutant
    outcome: str  # killed | survived | timeout | incompetent | no-op
    seconds: float


def load_config(path: Path = CONFIG) -> tuple[list[Module], list[str], list[str]]:
    """The modules to mutate (existing ones), excluded operator patterns, preloads."""
    cfg = tomllib.loads(path.read_text(encoding="utf-8"))
    mods = []
    for m in cfg["module"]:
        if not (ROOT / m["path"]).exists():
            if m.get("optional", False):
                continue
            raise SystemExit(f"mutate: {m['path']} (in {path.name}) does not exist")
        only = m.get("only")
        mods.append(Module(m["path"], tuple(m["tests"]), tuple(only) if only else None))
    preload = ["numpy", "pytest", "hypothesis", *cfg.get("preload", [])]
    return mods, list(cfg.get("exclude_operators", [])), preload


def _operators(exclude: list[str]):
    from cosmic_ray.plugins import get_operator, operator_names

    for name in operator_names():
        cls = get_operator(name)
        if cls.arguments() or any(re.search(p, name) for p in exclude):
            continue
        yield name, cls()


def _top_level(source: str) -> list[tuple[int, int, str]]:
    """(first line, last line, name) of each top-level definition."""
    out = []
    for node in ast.parse(source).body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            out.append((first, node.end_lineno or node.lineno, node.name))
    return out


def _normal(source: str) -> str:
    """The AST without annotations and docstrings (what can change behaviour)."""
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, ast.arg):
            node.annotation = None
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            node.returns = None
        elif isinstance(node, ast.AnnAssign):
            node.annotation = ast.Constant(None)
        body = getattr(node, "body", None)
        if (
            isinstance(body, list) and body and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str)
        ):
            body[0] = ast.Pass()
    return ast.dump(tree)


def enumerate_mutants(mod: Module, exclude: list[str]) -> list[Mutant]:
    """Every mutant of ``mod`` (within ``only``); ``after`` is filled in when it runs."""
    from cosmic_ray.ast import ast_nodes, get_ast

    source = (ROOT / mod.path).read_text(encoding="utf-8")
    lines = source.splitlines()
    defs = _top_level(source)
    out: list[Mutant] = []
    for name, op in _operators(exclude):
        tree = get_ast(source)
        positions = [
            start for node in ast_nodes(tree) for start, _end in op.mutation_positions(node)
        ]
        for occ, (line, _col) in enumerate(positions):
            definition = next((n for a, b, n in defs if a <= line <= b), "<module>")
            if mod.only is not None and definition not in mod.only:
                continue
            out.append(Mutant(mod.path, name, occ, line, definition, lines[line - 1].strip(), ""))
    return out


def mutated_source(m: Mutant) -> tuple[str, str]:
    """(original, mutated) source of ``m``'s module."""
    from cosmic_ray.mutating import mutate_code
    from cosmic_ray.plugins import get_operator

    original = (ROOT / m.path).read_text(encoding="utf-8")
    mutated = mutate_code(original, get_operator(m.operator)(), m.occurrence)
    if mutated is None:
        raise RuntimeError(f"cosmic-ray made no mutation for {m.key}")
    return original, mutated


def load_equivalent(path: Path = EQUIVALENT) -> list[dict[str, str]]:
    """Reviewed survivors: path, definition, before, after (the mutated line) and reason."""
    if not path.exists():
        return []
    return list(tomllib.loads(path.read_text(encoding="utf-8")).get("equivalent", []))


def is_equivalent(m: Mutant, known: list[dict[str, str]]) -> str | None:
    for e in known:
        if (e["path"], e["definition"], e["before"], e["after"]) == (
            m.path, m.definition, m.before, m.after,
        ):
            return e["reason"]
    return None


class Runner:
    """Runs tests in a scratch copy of the repository, one fork per mutant."""

    def __init__(self, scratch: Path, preload: list[str]) -> None:
        self.repo = scratch / "repo"
        shutil.copytree(ROOT, self.repo, ignore=_IGNORE)
        self.log = scratch / "pytest.log"
        sys.dont_write_bytecode = True  # a mutant must never be served from a stale .pyc
        import importlib

        for name in preload:  # imported once, shared by every fork
            importlib.import_module(name)

    def run(self, tests: tuple[str, ...], timeout: float) -> tuple[str, float]:
        t0 = time.perf_counter()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child
            rc = 3
            try:
                os.chdir(self.repo)
                sys.path.insert(0, str(self.repo))
                fd = os.open(self.log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                os.dup2(fd, 1)
                os.dup2(fd, 2)
                import hypothesis
                import pytest

                hypothesis.settings.register_profile(
                    "mutation", database=None, derandomize=True, print_blob=False
                )
                hypothesis.settings.load_profile("mutation")
                rc = int(pytest.main(["-x", "-q", "-p", "no:cacheprovider",
                                      "-W", "ignore::pytest.PytestAssertRewriteWarning", *tests]))
            except BaseException:
                import traceback

                traceback.print_exc()
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(rc)
        deadline = t0 + timeout
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if time.perf_counter() > deadline:
                os.kill(pid, 9)
                os.waitpid(pid, 0)
                return "timeout", time.perf_counter() - t0
            time.sleep(0.01)
        rc = os.waitstatus_to_exitcode(status)
        dt = time.perf_counter() - t0
        if rc == 0:
            return "survived", dt
        if rc == 1:
            return "killed", dt
        return "incompetent", dt  # collection/import error: the mutant does not load

    def mutant(self, m: Mutant, tests: tuple[str, ...], timeout: float) -> Result:
        original, mutated = mutated_source(m)
        new_lines = mutated.splitlines()
        m = replace(m, after=new_lines[m.line - 1].strip() if m.line <= len(new_lines) else "")
        try:
            if _normal(mutated) == _normal(original):
                return Result(m, "no-op", 0.0)  # annotations/docstrings only
        except SyntaxError:
            return Result(m, "incompetent", 0.0)
        target = self.repo / m.path
        target.write_text(mutated, encoding="utf-8")
        try:
            outcome, dt = self.run(tests, timeout)
        finally:
            target.write_text(original, encoding="utf-8")
        return Result(m, outcome, dt)

    def baseline(self, tests: tuple[str, ...]) -> float:
        outcome, dt = self.run(tests, 600.0)
        if outcome != "survived":
            print(self.log.read_text(encoding="utf-8")[-3000:], file=sys.stderr)
            raise SystemExit(f"mutate: the unmutated tests fail: {' '.join(tests)}")
        return dt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--module", action="append", help="only this module path (repeatable)")
    ap.add_argument("--sample", type=int,
                    help="run this many mutants of each module, drawn with --seed")
    ap.add_argument("--rerun", type=Path,
                    help="run only the mutants that survived in this --json report")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--list", action="store_true", help="count and list mutants, run nothing")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 if a mutant survives that equivalent.toml does not list")
    ap.add_argument("--json", type=Path, help="write every verdict here")
    ap.add_argument("--budget", type=float, help="stop starting mutants after this many s")
    args = ap.parse_args(argv)

    mods, exclude, preload = load_config()
    if args.module:
        unknown = set(args.module) - {m.path for m in mods}
        if unknown:
            ap.error(f"not in {CONFIG.name}: {', '.join(sorted(unknown))}")
        mods = [m for m in mods if m.path in args.module]
    rng = random.Random(args.seed)
    again = None
    if args.rerun is not None:
        again = {r["key"] for r in json.loads(args.rerun.read_text()) if r["outcome"] == "survived"}
    work: list[tuple[Module, Mutant]] = []
    for mod in mods:
        ms = enumerate_mutants(mod, exclude)
        print(f"{mod.path}: {len(ms)} mutants")
        if again is not None:
            ms = [m for m in ms if m.key in again]
        elif args.sample is not None and args.sample < len(ms):
            ms = sorted(rng.sample(ms, args.sample), key=lambda m: (m.line, m.operator))
        work += [(mod, m) for m in ms]
    if args.list:
        for _, m in work:
            print(f"  {m.key} [{m.definition}] {m.before}  ->  {m.after}")
        return 0
    known = load_equivalent()
    results: list[Result] = []
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="hrcdsl-mutation-") as tmp:
        runner = Runner(Path(tmp), preload)
        timeouts: dict[str, float] = {}
        for mod, m in work:
            if args.budget is not None and time.perf_counter() - t_start > args.budget:
                print(f"budget of {args.budget:.0f} s spent: {len(work) - len(results)} not run")
                break
            if mod.path not in timeouts:
                base = runner.baseline(mod.tests)
                timeouts[mod.path] = 3.0 * base + 10.0
                print(f"{mod.path}: baseline {base:.1f} s, timeout {timeouts[mod.path]:.0f} s")
            r = runner.mutant(m, mod.tests, timeouts[mod.path])
            results.append(r)
            if args.json and len(results) % 10 == 0:
                _write_json(args.json, results)
            m = r.mutant
            if r.outcome == "survived":
                why = is_equivalent(m, known)
                tag = "equivalent" if why else "SURVIVED"
                print(f"  {tag}: {m.key} [{m.definition}] {m.before}  ->  {m.after}")
    return _report(results, known, args)


def _write_json(path: Path, results: list[Result]) -> None:
    rows = [
        {**asdict(r.mutant), "key": r.mutant.key, "outcome": r.outcome,
         "seconds": round(r.seconds, 2)}
        for r in results
    ]
    path.write_text(json.dumps(rows, indent=1), encoding="utf-8")


def _report(results: list[Result], known: list[dict[str, str]], args) -> int:
    by_mod: dict[str, dict[str, int]] = {}
    unexplained = []
    for r in results:
        c = by_mod.setdefault(r.mutant.path, {})
        outcome = r.outcome
        if outcome == "no-op":
            continue
        if outcome == "survived" and is_equivalent(r.mutant, known):
            outcome = "equivalent"
        elif outcome == "survived":
            unexplained.append(r)
        c[outcome] = c.get(outcome, 0) + 1
    print(f"{'module':40} {'mutants':>7} {'killed':>6} {'equiv':>5} {'surv':>5} {'score':>6}")
    for path, c in sorted(by_mod.items()):
        n = sum(c.values())
        dead = c.get("killed", 0) + c.get("timeout", 0) + c.get("incompetent", 0)
        eq = c.get("equivalent", 0)
        score = dead / (n - eq) if n > eq else 1.0
        print(f"{path:40} {n:7d} {dead:6d} {eq:5d} {c.get('survived', 0):5d} {score:6.1%}")
    if args.json:
        _write_json(args.json, results)
    if args.check and unexplained:
        print(f"{len(unexplained)} surviving mutant(s) not in {EQUIVALENT.name}: kill them "
              "with a test or list them there with the reason", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
