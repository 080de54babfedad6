"""The examples in the docstrings of the interoperability modules and the sweep executor run, and every
public function has one."""

import doctest
import importlib
import inspect

import pytest

MODULES = ["granfault.interop.io", "granfault.interop.lammps", "granfault.interop.frames", "granfault.sweep"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    pytest.importorskip("ase.io", reason="the frames example reads its file back with ase")
    monkeypatch.chdir(tmp_path)
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted > 0
    assert result.failed == 0


@pytest.mark.parametrize("name", MODULES)
def test_every_public_function_documents_an_example(name):
    module = importlib.import_module(name)
    missing = []
    for attr in module.__all__:
        obj = getattr(module, attr)
        if inspect.isclass(obj) and issubclass(obj, BaseException):
            continue  # exceptions: their message is the documentation
        if inspect.isfunction(obj) or inspect.isclass(obj):
            doc = inspect.getdoc(obj) or ""
            if "Example" not in doc or not (">>>" in doc or "``" in doc):
                missing.append(attr)
    assert not missing, f"{name}: no example in the docstring of {missing}"
