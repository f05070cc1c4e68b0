"""Start the hrcdsl language server on stdin/stdout (for editors).

The server publishes the same diagnostics as 'hrcdsl check' while you type,
and answers hover, go to definition, find references, completion and the
document outline for .hrc files. An editor starts it for you; see
docs/editors.md for VS Code, Neovim, Helix and Emacs.

Example:
  hrcdsl lsp                      # what an editor runs
  hrcdsl lsp --log-file /tmp/hrcdsl-lsp.log --log-level debug
"""

from __future__ import annotations

import argparse


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``hrcdsl lsp`` options."""
    parser.add_argument(
        "--debounce",
        type=float,
        default=0.0,
        metavar="MS",
        help="wait this many milliseconds after an edit before checking (default 0: "
        "check at once; edits made during a check are coalesced anyway)",
    )
    parser.add_argument(
        "--log-file", metavar="FILE", help="write the server log here (default: stderr)"
    )
    parser.add_argument(
        "--log-level",
        choices=["debug", "info", "warning", "error"],
        default="warning",
        help="log verbosity (default: warning)",
    )


def run(args: argparse.Namespace) -> int:
    """Serve LSP over stdio until the client sends exit (or closes stdin); the exit code."""
    import logging
    import sys

    from hrcdsl.errors import UsageError

    if args.debounce < 0:
        raise UsageError(f"--debounce must be >= 0 milliseconds, got {args.debounce}")
    handler: logging.Handler
    if args.log_file:
        try:
            handler = logging.FileHandler(args.log_file, encoding="utf-8")
        except OSError as exc:
            raise UsageError(f"cannot open log file {args.log_file!r}: {exc.strerror}") from exc
    else:
        handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.addHandler(handler)
    root.setLevel(getattr(logging, args.log_level.upper()))

    from hrcdsl.lsp.server import build_server

    # stdout is the protocol channel: anything printed by mistake would corrupt it
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr
    server = build_server(debounce=args.debounce / 1000.0)
    server.start_io(stdin, stdout)
    if server.interrupted:
        return 130
    # LSP: exit code 0 after shutdown + exit, 1 when the client left without shutdown
    return 0 if server.shut_down else 1
