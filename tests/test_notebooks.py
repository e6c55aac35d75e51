"""Every notebook under notebooks/ runs top to bottom and leaves the figures it promises.

Each notebook is executed with nbclient in a fresh ``python3`` kernel started in an
empty temporary folder (the notebooks must not depend on the working directory), with
``COMFORT_PLANNER_FIGURES`` pointing at ``docs/`` so the run refreshes the README's
figures (without it a notebook writes next to itself). A notebook promises its
figures in its metadata, ``"docs_figures": ["fig04_path.png", ...]`` (file names under
``docs/``); a notebook without that key promises the ``.png`` file names that appear as
string literals in its code cells. Every promised file must exist after the run, have
been written by it, and be a PNG. The figures are committed: the notebooks save them
without software/date metadata, so an unchanged run rewrites them byte for byte.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
DOCS = ROOT / "docs"
KERNEL = "python3"
CELL_TIMEOUT_S = 300
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_PNG_LITERAL = re.compile(r"""["']([\w.-]+\.png)["']""")


@pytest.fixture(scope="module")
def kernel() -> str:
    """The ``python3`` kernelspec, installed into this environment if it is missing."""
    from jupyter_client.kernelspec import KernelSpecManager

    if KERNEL not in KernelSpecManager().find_kernel_specs():
        from ipykernel.kernelspec import install

        install(user=False, prefix=sys.prefix, kernel_name=KERNEL)
    assert KERNEL in KernelSpecManager().find_kernel_specs()
    return KERNEL


def promised_figures(nb) -> list[str]:
    """File names under docs/ the notebook says it writes."""
    if "docs_figures" in nb.metadata:
        return list(nb.metadata["docs_figures"])
    names = []
    for cell in nb.cells:
        if cell.cell_type == "code":
            names += [n for n in _PNG_LITERAL.findall(cell.source) if n not in names]
    return names


def test_there_are_notebooks():
    assert NOTEBOOKS, "no notebooks found under notebooks/"


def _setup_cell(path: Path) -> str:
    nb = nbformat.read(path, as_version=4)
    src = next(c.source for c in nb.cells if c.cell_type == "code")
    return "\n".join(line for line in src.splitlines() if not line.startswith("%"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_figure_folder_is_where_the_user_says(path: Path, tmp_path: Path):
    """The setup cell alone: env var first, then the notebook's folder, then the cwd."""
    code = _setup_cell(path) + "\nprint(FIGURES)"
    env = {k: v for k, v in os.environ.items() if k not in ("COMFORT_PLANNER_FIGURES",)}
    env["MPLBACKEND"] = "Agg"

    def folder(**extra) -> Path:
        out = subprocess.run(
            [sys.executable, "-c", code],
            cwd=tmp_path,
            env={**env, **extra},
            capture_output=True,
            text=True,
            check=True,
        )
        return Path(out.stdout.strip())

    assert folder(JPY_SESSION_NAME="") == tmp_path
    assert folder(JPY_SESSION_NAME=str(path)) == path.parent
    target = tmp_path / "figs" / "here"
    assert folder(COMFORT_PLANNER_FIGURES=str(target), JPY_SESSION_NAME=str(path)) == target
    assert target.is_dir()  # created


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs_and_writes_its_figures(path: Path, kernel: str, tmp_path: Path, monkeypatch):
    nb = nbformat.read(path, as_version=4)
    figures = promised_figures(nb)
    assert figures, f"{path.name} promises no figures under docs/"
    monkeypatch.setenv("COMFORT_PLANNER_FIGURES", str(DOCS))
    monkeypatch.delenv("JPY_SESSION_NAME", raising=False)
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT_S,
        kernel_name=kernel,
        resources={"metadata": {"path": str(tmp_path)}},  # not the notebook's folder
    )
    started = time.time()
    try:
        client.execute()
    except nbclient.exceptions.CellExecutionError as exc:
        pytest.fail(f"{path.name}: a cell raised:\n{exc}", pytrace=False)
    # "Runnable top to bottom in well under two minutes" (kernel start included).
    elapsed = time.time() - started
    assert elapsed < 90.0, f"{path.name} took {elapsed:.0f} s"
    errors = [
        out
        for cell in nb.cells
        if cell.cell_type == "code"
        for out in cell.get("outputs", [])
        if out.get("output_type") == "error"
    ]
    assert not errors, f"{path.name}: {errors[0].get('ename')}: {errors[0].get('evalue')}"
    assert list(tmp_path.iterdir()) == [], "the notebook wrote into its working directory"
    for name in figures:
        png = DOCS / name
        assert png.is_file(), f"{path.name} did not write docs/{name}"
        # Written by this run (1 s slack for coarse file-system clocks).
        assert png.stat().st_mtime >= started - 1.0, f"docs/{name} is older than the run"
        with png.open("rb") as f:
            assert f.read(8) == PNG_MAGIC, f"docs/{name} is not a PNG"
