"""Execute the notebooks top to bottom and store their outputs (text and inline PNG figures).

    python notebooks/execute.py [NOTEBOOK.ipynb ...]     # default: every notebook here

Jupyter itself is not a dependency of augdrake, so this runs the code cells in one Python
namespace the way a kernel would (in a scratch working directory, with the non-interactive Agg
backend set from outside the notebook) and writes what a kernel with the inline backend would
show: stdout/stderr, the value of a cell's last expression, and every figure the cell left open
(as a PNG, then closed, as the inline backend does). The stored outputs are what GitHub and
Jupyter show before anyone runs a cell; tests/core/test_notebooks.py executes the notebooks
fresh with the same `run_cells` and checks the stored figures are still the ones they draw.
"""

from __future__ import annotations

import ast
import base64
import contextlib
import io
import json
import os
import sys
import tempfile
from pathlib import Path

# Small PNGs keep the repository light (a figure is ~30-100 kB at this resolution) while staying
# readable on GitHub, which shows them at their pixel size.
FIGURE_DPI = 72


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=FIGURE_DPI, bbox_inches="tight")
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _lines(text: str) -> list[str]:
    return text.splitlines(keepends=True)


def _run_one(src: str, name: str, ns: dict):
    """Execute one cell; returns (stdout, stderr, repr of the last expression or None)."""
    tree = ast.parse(src, name)
    last = None
    if tree.body and isinstance(tree.body[-1], ast.Expr):
        last = ast.Expression(tree.body.pop().value)
    out, err = io.StringIO(), io.StringIO()
    value = None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        exec(compile(tree, name, "exec"), ns)
        if last is not None:
            value = eval(compile(last, name, "eval"), ns)
    return out.getvalue(), err.getvalue(), (None if value is None else repr(value))


def run_cells(nb: dict, label: str) -> list[list[dict]]:
    """Run every code cell of `nb` in order in one namespace; the outputs of each code cell.

    The caller sets the matplotlib backend (a non-interactive one) before calling."""
    import matplotlib.pyplot as plt

    ns = {"__name__": "__notebook__"}
    outputs = []
    count = 0
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] != "code":
            continue
        count += 1
        stdout, stderr, value = _run_one("".join(cell["source"]), f"{label}[cell {i}]", ns)
        cell_out = []
        for stream, text in (("stdout", stdout), ("stderr", stderr)):
            if text:
                cell_out.append({"output_type": "stream", "name": stream, "text": _lines(text)})
        if value is not None:
            cell_out.append({"output_type": "execute_result", "execution_count": count,
                             "data": {"text/plain": _lines(value)}, "metadata": {}})
        for num in plt.get_fignums():
            fig = plt.figure(num)
            w, h = fig.get_size_inches() * fig.dpi
            cell_out.append({"output_type": "display_data", "metadata": {},
                             "data": {"image/png": _png(fig),
                                      "text/plain": [f"<Figure size {w:g}x{h:g} with "
                                                     f"{len(fig.axes)} Axes>"]}})
        plt.close("all")
        outputs.append(cell_out)
    return outputs


def execute(path: Path) -> None:
    nb = json.loads(path.read_text())
    here = Path.cwd()
    with tempfile.TemporaryDirectory(prefix="nb-") as tmp:
        os.chdir(tmp)
        try:
            outputs = iter(run_cells(nb, path.name))
        finally:
            os.chdir(here)
    count = 0
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            count += 1
            cell["outputs"] = next(outputs)
            cell["execution_count"] = count
    path.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n")


def main(argv: list[str]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    paths = [Path(a) for a in argv] or sorted(Path(__file__).resolve().parent.glob("*.ipynb"))
    for p in paths:
        execute(p)
        cells = json.loads(p.read_text())["cells"]
        size = sum(len(json.dumps(c.get("outputs", []))) for c in cells)
        print(f"{p.name}: outputs {size / 1e3:.0f} kB")


if __name__ == "__main__":
    main(sys.argv[1:])
