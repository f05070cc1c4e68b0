"""Import a program from another system as .hrc source.

    hrcdsl import seed FILE [-o OUT.hrc] [--behaviors MAP.toml]

reads SEED's long-term memory (a Prolog file of schema/2 and goal/2 clauses,
hand-written 'a.b' keys or Prolog listing's '[a|b]') and writes a formatted
.hrc program (stdout, or OUT.hrc) that 'hrcdsl check' accepts. Leaves
'schema(x(_), [])' become behaviors through the behavior map (TOML: SEED leaf
name -> primitive, target, resource, effects); without one they are 'monitor'
behaviors and the output's header says so. Whatever cannot be mapped is
dropped with a located warning (S2xx) naming the SEED line; the last line on
stderr counts clauses read / mapped / dropped.

Exit status: 0 imported (warnings allowed), 1 the output does not check (a
bug: please report it), 2 a file that cannot be read, is not Prolog, or a bad
behavior map.

Example:
    hrcdsl import seed examples/seed/pick_place.pl
        --behaviors examples/seed/pick_place.toml -o pp.hrc

The mapping, what is dropped and why: docs/seed.md.
"""

from __future__ import annotations

import argparse
import os
import sys

from hrcdsl.errors import UsageError

MAX_BYTES = 20_000_000


def configure(parser: argparse.ArgumentParser) -> None:
    """Add ``hrcdsl import``'s arguments."""
    parser.add_argument("format", choices=("seed",), help="the source system (seed: SEED's LTM)")
    parser.add_argument("file", metavar="FILE", help="the SEED long-term memory (Prolog)")
    parser.add_argument("-o", "--output", metavar="OUT.hrc", help="write here (default: stdout)")
    parser.add_argument(
        "--behaviors",
        metavar="MAP.toml",
        help="behavior map: SEED leaf -> primitive, target, resource, effects",
    )


def _read(path: str, what: str) -> str:
    try:
        size = os.path.getsize(path)
        if size > MAX_BYTES:
            raise UsageError(f"{path}: {what} too large: {size} bytes (limit {MAX_BYTES:,})")
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise UsageError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if b"\x00" in data:
        raise UsageError(f"{path}: binary file, not a {what}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")  # SEED's files are Italian-commented Latin-1 at times


def run(args: argparse.Namespace) -> int:
    """Import; print warnings and the counts to stderr; 0/1/2 as documented."""
    from hrcdsl.commands.check import format_text, print_diagnostics
    from hrcdsl.lang import check_source
    from hrcdsl.lang.seed import SeedImportError, import_seed, parse_behavior_map

    text = _read(args.file, "SEED file")
    try:
        bmap = None
        if args.behaviors:
            bmap = parse_behavior_map(_read(args.behaviors, "behavior map"), args.behaviors)
        result = import_seed(text, args.file, bmap)
    except SeedImportError as exc:
        from hrcdsl.commands.check import _Sources

        src = _Sources()
        for w in exc.warnings:
            print(format_text(w, src), file=sys.stderr)
        print(format_text(exc.diagnostic, src), file=sys.stderr)
        return 2
    from hrcdsl.commands.check import _Sources

    sources = _Sources()
    for w in result.warnings:
        print(format_text(w, sources), file=sys.stderr)
    out_name = args.output or "<stdout>"
    checked = check_source(result.text, out_name if args.output else "<import>", read=lambda p: "")
    st = result.stats
    if not checked.ok:
        print_diagnostics(list(checked.diagnostics), sys.stderr)
        print(
            "hrcdsl import: the imported program does not check (an importer bug)", file=sys.stderr
        )
        return 1
    if args.output:
        try:
            with open(args.output, "w", encoding="utf-8") as fh:
                fh.write(result.text)
        except OSError as exc:
            raise UsageError(f"cannot write {args.output}: {exc.strerror or exc}") from None
    else:
        sys.stdout.write(result.text)
    print(
        f"{args.file}: {st.read} clauses read, {st.mapped} mapped, {st.dropped} dropped "
        f"({len(result.warnings)} warnings) -> {out_name}",
        file=sys.stderr,
    )
    return 0
