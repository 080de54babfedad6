"""Shared fixtures: small systems that run in well under a second, and the helpers of the
run-directory tests (the ``tiny`` preset, a `granfault` child process to kill)."""

import contextlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import granfault as gf
from granfault.cli import main

#: A fault small enough for tests: 5 × 5 box, W = 3, short preparation.
TINY_FAULT = dict(lx=5.0, ly=5.0, width=3.0, compress_time=10.0, thermalize_time=10.0, relax_time=10.0,
                  kick_interval=5.0, seed=3)
#: The parameters of the ``tiny`` preset (the seed is the run's, 0 by default).
TINY = {k: v for k, v in TINY_FAULT.items() if k != "seed"}


@pytest.fixture(scope="session")
def tiny_fault():
    """A prepared tiny fault (session-wide; clone it before running)."""
    return gf.Fault(**TINY_FAULT)


def lattice(n_side: int, spacing: float = 1.2, jitter: float = 0.05, seed: int = 0) -> np.ndarray:
    """n_side³ grain centres on a jittered cubic lattice starting at (spacing/2, ...)."""
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) * spacing
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    return pos + rng.uniform(-jitter, jitter, pos.shape)


@pytest.fixture
def gas():
    """A periodic frictional gas of 125 grains with random velocities (no bodies)."""
    rng = np.random.default_rng(1)
    pos = lattice(5)
    return gf.System(pos, lx=6.0, ly=6.0, velocities=rng.normal(0, 0.5, pos.shape), dt=1e-3)


@pytest.fixture
def tiny_preset(monkeypatch):
    """``granfault run fault --preset tiny``: the tiny fault, until 30 by default."""
    from granfault.fault import cli as fault_cli
    monkeypatch.setitem(fault_cli.PRESETS, "tiny", {"params": TINY, "until": 30.0})


@contextlib.contextmanager
def preset_as(name: str, params: dict, until: float = 30.0):
    """``granfault run fault --preset NAME`` runs ``params`` inside the block (for module-scope
    fixtures, where ``monkeypatch`` is not available); the presets are restored after it."""
    from granfault.fault import cli as fault_cli

    saved = dict(fault_cli.PRESETS)
    fault_cli.PRESETS[name] = {"params": params, "until": until}
    try:
        yield
    finally:
        fault_cli.PRESETS.clear()
        fault_cli.PRESETS.update(saved)


def cli(*args) -> int:
    """`granfault ARGS` in this process (arguments turned to text); the exit code."""
    return main([str(a) for a in args])


def spawn(argv: list, preset: dict) -> subprocess.Popen:
    """`granfault ARGV` in a child process, with the preset ``tiny`` set to ``preset``."""
    code = ("import sys, granfault.fault.cli as c; from granfault.cli import main; "
            f"c.PRESETS['tiny'] = {{'params': {preset!r}, 'until': 30.0}}; sys.exit(main(sys.argv[1:]))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.Popen([sys.executable, "-c", code, *map(str, argv)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(cond, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Poll ``cond()`` every 20 ms until it holds; fail if ``proc`` ends first or after ``timeout`` s."""
    end = time.monotonic() + timeout
    while not cond():
        if proc.poll() is not None:
            raise AssertionError(f"the run ended early (rc {proc.returncode}): {proc.stderr.read()}")
        if time.monotonic() > end:
            proc.kill()
            raise AssertionError("timed out")
        time.sleep(0.02)


def checkpoint_time(out: Path) -> float:
    """The time of run directory ``out``'s last checkpoint (-1 before the first)."""
    try:
        return json.loads((out / "manifest.json").read_text())["time"]
    except (OSError, ValueError, KeyError):
        try:  # format 1 (be837af): run.json's time
            return json.loads((out / "run.json").read_text()).get("time", -1.0)
        except (OSError, ValueError):
            return -1.0
