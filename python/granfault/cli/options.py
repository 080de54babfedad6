"""Helpers shared by the studies' command-line modules: option parsing and messages."""

from __future__ import annotations

import argparse

__all__ = ["float_list", "say"]


def float_list(text: str, name: str) -> tuple[float, ...]:
    """Comma-separated numbers of option ``name`` (e.g. ``"1,2.5,4"``); empty items are skipped."""
    from granfault.errors import InvalidParameterError

    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise InvalidParameterError(
            f"invalid parameter `{name}`: {text!r} is not a comma-separated list of numbers") from None


def say(args: argparse.Namespace, msg: str) -> None:
    """Print ``msg`` (flushed) unless the command ran with ``--quiet``."""
    if not getattr(args, "quiet", False):
        print(msg, flush=True)
