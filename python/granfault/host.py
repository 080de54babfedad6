"""The machine a run or benchmark ran on, for the records that compare speeds and report results."""

from __future__ import annotations

import os
import platform
from pathlib import Path

__all__ = ["cpu_description", "host_description"]


def cpu_description() -> str:
    """The CPU's model name and whether it has AVX-512 (from /proc/cpuinfo where there is one),
    with the instruction sets the engine can run here."""
    import granfault as gf

    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor() or platform.machine()
    name = next((ln.split(":", 1)[1].strip() for ln in info.splitlines() if ln.startswith("model name")), "?")
    return f"{name} ({'with' if 'avx512f' in info else 'without'} AVX-512; instruction sets {gf.instruction_sets()})"


def host_description() -> str:
    """:func:`cpu_description` and the number of cores."""
    return f"{cpu_description()}, {os.cpu_count()} cores"
