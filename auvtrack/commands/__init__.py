"""One module per ``auvtrack`` subcommand: each has ``NAME``, ``add_parser(subparsers)``
and ``execute(args) -> int`` (an exit status)."""
