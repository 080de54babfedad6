"""Helpers shared by the studies' command-line modules: option parsing and messages."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["INT_MIN", "OPTION_BOUNDS", "float_list", "harden", "parse_overrides", "preset", "say"]

_GT0: dict[str, float] = {"gt": 0.0}
_GE0: dict[str, float] = {"ge": 0.0}

#: Bounds of the numeric options of every sub-command (keywords of :func:`granfault.checks.number`);
#: :func:`harden` applies them, and refuses NaN and infinities for every other float option.
OPTION_BOUNDS: dict[str, dict[str, float]] = {
    "--until": _GT0, "--checkpoint": _GE0, "--f-min": _GT0, "--f-max": _GT0, "--a-min": _GT0, "--a-max": _GT0,
    "--t-transient": _GE0, "--t-avg": _GT0, "--dt-max": _GT0, "--steps-per-period": _GT0, "--amp": _GE0,
    "--freq": _GT0, "--dt": _GT0, "--t-end": _GT0, "--omega-p": _GT0, "--alpha-p": _GE0, "--window": _GT0,
    "--t-obs": _GE0, "--duration": _GT0, "--v-rest": _GT0, "--max-time": _GT0, "--fraction": {"gt": 0.0, "lt": 1.0},
    "--rho": _GT0, "--transient": _GE0, "--kn": _GT0, "--amplitude": _GE0, "--wall-limit": _GT0, "--damping": _GE0,
}
#: Smallest value of the integer options (other integer options: >= 0; ``--threads`` whose
#: default is 0, "all cores", also accepts 0).
INT_MIN = {"--nf": 1, "--na": 1, "--repeats": 1, "--record-every": 1, "--sample-every": 1, "--workers": 1,
           "--seeds": 1, "--threads": 1}


def harden(parser: argparse.ArgumentParser) -> None:
    """Give every ``type=float`` / ``type=int`` option of ``parser`` and its sub-commands the checks
    of :data:`OPTION_BOUNDS` / :data:`INT_MIN` (finite, in range), so a bad number is refused by
    the parser, before any work."""
    from granfault.checks import count_option, float_option

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in set(action.choices.values()):
                harden(sub)
            continue
        if not action.option_strings:
            continue
        name = max(action.option_strings, key=len)
        if action.type is float:
            action.type = float_option(name, **OPTION_BOUNDS.get(name, {}))
        elif action.type is int:
            action.type = count_option(name, ge=0 if action.default == 0 else INT_MIN.get(name, 0))


def float_list(text: str, name: str, *, nonempty: bool = False, **bounds: float) -> tuple[float, ...]:
    """Comma-separated numbers of option ``name`` (e.g. ``"1,2.5,4"``); empty items are skipped.
    Each must be finite and within ``bounds`` (keywords of :func:`granfault.checks.number`);
    ``nonempty`` refuses a list without any number."""
    from granfault.checks import numbers
    from granfault.errors import InvalidParameterError

    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InvalidParameterError(
            f"invalid parameter `{name}`: {text!r} is not a comma-separated list of numbers") from None
    return numbers(name, values, **bounds) if values or nonempty else ()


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


def parse_overrides(items: list[str], params: type, *, exclude: tuple[str, ...] = (), hint: str = "") -> dict[str, Any]:
    """The ``--set NAME=VALUE`` items as fields of the dataclass ``params``: NAME a field not in
    ``exclude``, VALUE of the field's type (an integer for ``int`` fields, a number for ``float``
    ones, text for ``str`` ones) or ``none`` for the optional fields. A bad item is an
    InvalidParameterError naming it and the fix; the values' ranges are left to the dataclass's
    ``validate``."""
    from dataclasses import fields

    from granfault.errors import InvalidParameterError

    settable = {f.name: str(f.type) for f in fields(params) if f.name not in exclude}
    out: dict[str, Any] = {}
    for item in items:
        name, eq, text = item.partition("=")
        name, text = name.strip(), text.strip()
        if not eq or name not in settable:
            raise InvalidParameterError(f"invalid parameter `--set`: {item!r} is not NAME=VALUE with NAME one of "
                                        f"{sorted(settable)}" + (f" ({hint})" if hint else ""))
        if name in out:
            raise InvalidParameterError(f"invalid parameter `--set`: {name} is set twice; keep one")
        kind = settable[name]
        optional = "None" in kind
        try:
            if optional and text.lower() == "none":
                out[name] = None
            elif kind.startswith("int"):
                out[name] = int(text)
            elif kind.startswith("str"):
                out[name] = text
            else:
                out[name] = float(text)
        except ValueError:
            what = "an integer" if kind.startswith("int") else "a number"
            raise InvalidParameterError(f"invalid parameter `--set`: {name}={text!r} is not {what}"
                                        + (" or none" if optional else "")) from None
    return out
