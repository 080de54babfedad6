"""Static checks of the Python sources: ruff's lints and mypy's types (both in the test extras).

They run on the source tree (``python/``, ``tests/``, ``benches/`` beside this folder); a test run
against an installed wheel without the sources skips them.
"""

import subprocess
import sys
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parent.parent
needs_sources = pytest.mark.skipif(not (TOP / "python" / "granfault").is_dir(),
                                   reason="no source tree beside the tests")


@needs_sources
def test_ruff_finds_nothing():
    pytest.importorskip("ruff", reason="ruff is in the test extras")
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "python", "tests", "benches"], cwd=TOP,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


@needs_sources
def test_mypy_finds_nothing():
    pytest.importorskip("mypy", reason="mypy is in the test extras")
    r = subprocess.run([sys.executable, "-m", "mypy", "python/granfault"], cwd=TOP, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
