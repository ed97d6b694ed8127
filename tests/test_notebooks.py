"""The notebooks show their figures when run top to bottom in a fresh kernel (issue 14, item 5).

``make test`` also runs them with nbmake, which fails on an error but not on a figure that prints
``<Figure size ...>`` instead of drawing itself; this test executes each notebook in a new kernel
and reads its outputs.
"""

from __future__ import annotations

from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
#: Seconds one cell may take (04 repairs and exports a show; on a loaded 2-core machine a cell took
#: up to about a minute), and seconds for the kernel to start.
TIMEOUT = 300
STARTUP_TIMEOUT = 120


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_executed_notebook_contains_its_figures(path):
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=TIMEOUT, startup_timeout=STARTUP_TIMEOUT, kernel_name="python3",
                   store_widget_state=True,
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    # what a widget's Output area displayed (notebook 01 draws inside one, under its sliders)
    state = nb.metadata.get("widgets", {}).get("application/vnd.jupyter.widget-state+json", {})
    outputs += [o for model in state.get("state", {}).values()
                for o in model.get("state", {}).get("outputs", [])]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    unrendered = [o["data"]["text/plain"] for o in outputs
                  if "image/png" not in o.get("data", {})
                  and str(o.get("data", {}).get("text/plain", "")).startswith("<Figure size")]
    assert images, f"{path.name}: no figure was drawn"
    assert not unrendered, f"{path.name}: figures printed as text: {unrendered}"
