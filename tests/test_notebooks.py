"""Execute the example notebooks end to end on their small presets (marker ``notebook``).

Each notebook runs in a fresh ``python3`` kernel, in a temporary working directory, with a
timeout; deselect them with ``pytest -m 'not notebook'``.
"""

import os
import time
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))
#: Seconds a notebook may take (each is sized for about 1–2 min on 2 cores).
TIMEOUT = 600


def test_the_three_notebooks_exist():
    names = [p.name for p in NOTEBOOKS]
    assert names == ["01_stick_slip.ipynb", "02_perturbation_scan.ipynb", "03_shaken_bed.ipynb"]


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path):
    nbformat = pytest.importorskip("nbformat",
                                   reason="executing the notebooks needs nbformat (pip install granfault[test])")
    nbclient = pytest.importorskip("nbclient",
                                   reason="executing the notebooks needs nbclient (pip install granfault[test])")
    pytest.importorskip("ipykernel", reason="executing the notebooks needs a python3 kernel (pip install ipykernel)")
    nb = nbformat.read(path, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
        f"{path.name} is stored with outputs; clear them before committing"
    env_backend = os.environ.get("MPLBACKEND")
    os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
    try:
        client = nbclient.NotebookClient(nb, timeout=TIMEOUT, kernel_name="python3",
                                         resources={"metadata": {"path": str(tmp_path)}})
        t0 = time.perf_counter()
        client.execute()
        wall = time.perf_counter() - t0
    finally:
        if env_backend is None:
            os.environ.pop("MPLBACKEND", None)
        else:
            os.environ["MPLBACKEND"] = env_backend
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    figures = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                  if "image/png" in o.get("data", {}))
    assert figures >= 2, f"{path.name} drew {figures} figures"
    print(f"{path.name}: {wall:.0f} s")
