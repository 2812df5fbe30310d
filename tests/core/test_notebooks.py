"""Every notebook in notebooks/ executes top to bottom, headless, and its stored outputs are
those of the code as it stands (the figures GitHub and Jupyter show before anyone runs it)."""

import importlib.util
import json
from pathlib import Path

import matplotlib
import pytest

# The backend is set from outside, as MPLBACKEND would be: a notebook that called
# matplotlib.use() itself would override Jupyter's inline backend and show no figure.
matplotlib.use("Agg")

NOTEBOOK_DIR = Path(__file__).resolve().parents[2] / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
_spec = importlib.util.spec_from_file_location("nb_execute", NOTEBOOK_DIR / "execute.py")
nb_execute = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(nb_execute)


def _figures(outputs):
    return sum(1 for o in outputs if "image/png" in o.get("data", {}))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_runs_and_stored_figures_are_current(path, monkeypatch, tmp_path):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(tmp_path)
    nb = json.loads(path.read_text())
    fresh = nb_execute.run_cells(nb, path.name)
    stored = [c.get("outputs", []) for c in nb["cells"] if c["cell_type"] == "code"]
    assert [_figures(o) for o in stored] == [_figures(o) for o in fresh], \
        f"stored figures of {path.name} are stale: run python notebooks/execute.py"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_leaves_the_backend_to_jupyter(path):
    nb = json.loads(path.read_text())
    code = "".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    assert "matplotlib.use(" not in code
    assert _figures(o for c in nb["cells"] for o in c.get("outputs", [])) > 0


def test_stored_outputs_stay_small():
    total = sum(len(json.dumps(c.get("outputs", []))) for p in NOTEBOOKS
                for c in json.loads(p.read_text())["cells"])
    assert total < 2_000_000


def test_there_are_notebooks():
    assert NOTEBOOKS
