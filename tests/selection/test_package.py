"""The layout of :mod:`skeegvid.selection`: public names, old homes, light imports."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import skeegvid
import skeegvid.plot_selection
import skeegvid.segmenters
import skeegvid.selection
import skeegvid.selection.plot
from skeegvid.selection import CandidateSelector, cell_index_map, masks_to_cells

PACKAGE = Path(skeegvid.selection.__file__).parent


def test_public_names_import_from_the_package():
    assert callable(cell_index_map) and callable(masks_to_cells)
    assert skeegvid.CandidateSelector is CandidateSelector
    for name in skeegvid.selection.__all__:
        assert getattr(skeegvid.selection, name).__module__.startswith("skeegvid.selection.")


def test_old_segmenters_module_reexports_the_same_objects():
    for name in skeegvid.segmenters.__all__:
        assert getattr(skeegvid.segmenters, name) is getattr(skeegvid.selection, name)


def test_old_plot_module_reexports_the_same_function():
    assert skeegvid.plot_selection.plot_selection is skeegvid.selection.plot.plot_selection


def test_import_loads_neither_torch_nor_the_estimators_nor_pyplot():
    code = (
        "import sys, skeegvid.selection, skeegvid.segmenters, skeegvid.plot_selection\n"
        "heavy = ('torch', 'braindecode', 'skorch', 'moabb', 'mne', 'matplotlib', "
        "'skeegvid.classifier', 'skeegvid.pretrain', 'skeegvid.demo')\n"
        "print(sorted(m for m in sys.modules if m.startswith(heavy)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert out == "[]", out


def test_no_module_switches_the_matplotlib_backend():
    for file in sorted(PACKAGE.glob("*.py")):
        for node in ast.walk(ast.parse(file.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr == "use":
                assert getattr(node.value, "id", None) != "matplotlib", file.name
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                assert not any("pyplot" in n for n in names), file.name
