"""The ``granfault`` command line: the entry point (:mod:`~granfault.cli.main`), options shared by
the studies' commands (:mod:`~granfault.cli.options`), run directories (:mod:`~granfault.cli.rundir`)
and the progress display (:mod:`~granfault.cli.progress`). Each study registers its own
sub-commands from its ``cli`` module.
"""

from granfault.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
