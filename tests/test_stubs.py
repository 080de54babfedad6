"""The hand-written stubs of the native module match the binary (mypy.stubtest)."""

import subprocess
import sys

import pytest


def test_stubs_match_the_native_module():
    pytest.importorskip("mypy.stubtest", reason="mypy is in the test extras")
    r = subprocess.run([sys.executable, "-m", "mypy.stubtest", "granfault._core"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_package_is_typed():
    import importlib.resources
    assert importlib.resources.files("granfault").joinpath("py.typed").is_file()


def test_boundary_names():
    """The engine's law accessor is ``law`` (no ``get_`` prefix) and every public module lists
    its names in ``__all__`` (each of them defined)."""
    import importlib
    import pkgutil

    import granfault
    from granfault import _core

    assert hasattr(_core.Simulation, "law") and not hasattr(_core.Simulation, "get_law")
    missing = []
    for info in pkgutil.walk_packages(granfault.__path__, "granfault."):
        if info.name.rsplit(".", 1)[-1].startswith("_"):
            continue
        module = importlib.import_module(info.name)
        names = getattr(module, "__all__", None)
        if names is None:
            missing.append(info.name)
            continue
        assert all(hasattr(module, n) for n in names), info.name
    assert not missing, f"modules without __all__: {missing}"
