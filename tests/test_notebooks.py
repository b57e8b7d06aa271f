"""Execute the tutorial notebooks in fast mode (DUALADAPT_FAST=1).

The stored notebooks carry the outputs of a full-size run; here each one is
executed afresh (in memory, the files are not rewritten) with few trials.
"""

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
NAMES = [
    "01_getting_started.ipynb",
    "02_reproduce_the_paper.ipynb",
    "03_caution_and_probing.ipynb",
    "04_your_own_plant.ipynb",
    "05_continuous_time_plant.ipynb",
    "06_benchmark_suite.ipynb",
    "07_dual_vs_classical.ipynb",
    "08_nominal_model_and_rbf.ipynb",
    "09_probing_and_the_optimum.ipynb",
    "10_your_plant_step_by_step.ipynb",
]


def test_the_notebooks_are_there():
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_stored_notebook_is_executed_and_has_a_fast_mode(name):
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.execution_count for c in code), "store it executed"
    assert not any(o.output_type == "error" for c in code for o in c.outputs)
    assert any('os.environ.get("DUALADAPT_FAST")' in c.source for c in code)


@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs_in_fast_mode(name, monkeypatch):
    monkeypatch.setenv("DUALADAPT_FAST", "1")  # inherited by the kernel
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    # one BLAS thread, as run_study's workers have: the notebooks' direct
    # simulate/run_closed_loop calls factor small matrices, which two
    # threads on a busy 2-core machine make several times slower
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=120,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    client.execute()  # raises CellExecutionError on the first failing cell
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    # every notebook draws figures, and they reach the reader as images
    assert any("image/png" in o.get("data", {}) for o in outputs)
    texts = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "Traceback" not in texts
