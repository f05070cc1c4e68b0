"""One module per ``hrcdsl`` subcommand: ``configure(parser)`` and ``run(args) -> int``."""
