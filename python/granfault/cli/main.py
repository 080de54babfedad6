"""The ``granfault`` command line.

Each study's ``cli`` module registers its own sub-commands through ``register_cli(subparsers)``; this
file only assembles them, so a topic's options live next to the code they drive.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

__all__ = ["COMMAND_MODULES", "build_parser", "main"]

#: Modules that contribute sub-commands, in the order ``granfault --help`` lists them.
COMMAND_MODULES = (
    "granfault.fault.cli",
    "granfault.replicas.cli",
    "granfault.endogenous.cli",
    "granfault.vibration.cli",
    "granfault.block.cli",
    "granfault.accuracy.cli",
    "granfault.reproduce.cli",
)


def version_text() -> str:
    """``granfault --version``: the package version and what the engine can run with here."""
    import os

    from granfault import __version__, instruction_sets

    forced = os.environ.get("GRANFAULT_ISA", "")
    how = (f"GRANFAULT_ISA={forced} forces one" if forced not in ("", "auto")
           else "each run times them on its first steps and keeps the fastest; GRANFAULT_ISA forces one")
    return f"granfault {__version__}\ninstruction sets on this CPU: {', '.join(instruction_sets())} ({how})"


class _PrintVersion(argparse.Action):
    """``--version``: :func:`version_text` as written (argparse's own action would rewrap it)."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="granfault",
        description="Discrete-element simulations of granular faults and vibrated granular media.",
    )
    parser.add_argument("--version", action=_PrintVersion, nargs=0, help="show the version and the instruction sets "
                                                                         "this CPU runs, and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register_cli(sub)
    from granfault.cli.options import harden

    harden(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    from granfault.errors import GranfaultError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GranfaultError as exc:
        print(f"granfault: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader of stdout went away (e.g. `granfault ... | head`): stop quietly, as a Unix
        # filter does, with stdout pointed at /dev/null so the exit's flush cannot fail again
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141

