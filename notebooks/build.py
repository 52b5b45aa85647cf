"""Build the teaching notebooks (``NN_name.ipynb``) from their plain-text sources.

Each notebook's source is ``notebooks/NN_name.py`` in jupytext's *percent* format: a
``# %%`` line starts a code cell, ``# %% [markdown]`` a markdown cell (its lines commented
with ``# ``).  It is an ordinary Python file for an editor (highlighting, linting, running a
cell), and Jupyter opens it as a notebook when jupytext is installed (``pip install
jupytext``; in JupyterLab: right-click, *Open With*, *Notebook*).  Edit the ``.py``, then::

    python notebooks/build.py            # (re)write every NN_*.ipynb from its NN_*.py
    python notebooks/build.py 03 07      # only those whose name starts so
    python notebooks/build.py --check    # exit 1 if a committed .ipynb differs from its source

Every ``notebooks/[0-9][0-9]_*.py`` is a notebook source.  The ``.ipynb`` are written WITHOUT
outputs and execution counts, with deterministic cell ids, so that the same source gives the
same bytes (tests/test_notebooks.py checks both, and runs each notebook once with nbclient,
the kernel's working directory ``notebooks/``).
"""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: the notebook metadata of every built .ipynb
METADATA = {
    "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
    "language_info": {"name": "python"},
}


def sources(folder: Path = HERE) -> list[Path]:
    """The notebook sources of ``folder``: every ``NN_*.py``, in order."""
    return sorted(folder.glob("[0-9][0-9]_*.py"))


def notebook(source: Path):
    """The nbformat v4 notebook of a percent-format source, without outputs."""
    import jupytext
    import nbformat

    nb = jupytext.read(source, fmt="py:percent")
    nb.metadata = nbformat.from_dict(METADATA)
    for i, cell in enumerate(nb.cells):
        cell.metadata = nbformat.NotebookNode()
        cell["id"] = f"cell-{i:02d}"      # deterministic ids: same source, same file
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
    nbformat.validate(nb)
    return nb


def render(source: Path) -> str:
    """The text of the ``.ipynb`` built from ``source``."""
    import nbformat
    return nbformat.writes(notebook(source)) + "\n"


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    check = "--check" in args
    prefixes = [a for a in args if a != "--check"]
    status = 0
    for source in sources():
        if prefixes and not any(source.stem.startswith(p) for p in prefixes):
            continue
        path = source.with_suffix(".ipynb")
        text = render(source)
        if check:
            same = path.is_file() and path.read_text() == text
            print(f"{'ok  ' if same else 'DIFF'} {path.name}")
            status |= 0 if same else 1
        else:
            path.write_text(text)
            print(f"wrote {path.name}")
    return status


if __name__ == "__main__":
    sys.exit(main())
