"""Helpers shared by the studies' command-line modules: option parsing and messages."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["float_list", "preset", "say"]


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


def preset(presets: dict[str, dict[str, Any]], name: str) -> dict[str, Any]:
    """A copy of the preset ``name`` of ``presets``; an unknown name is an error naming the choices."""
    from granfault.errors import InvalidParameterError

    if name not in presets:
        raise InvalidParameterError(f"invalid parameter `--preset`: unknown preset {name!r}; "
                                    f"choose one of {sorted(presets)}")
    return dict(presets[name])
