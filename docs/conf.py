"""Sphinx configuration of the skeegvid documentation.

Build (warnings are errors)::

    pip install -e ".[docs]" && sphinx-build -W -b html docs docs/_build/html

Environment variables:

``SKEEGVID_DOCS_GALLERY``
    ``1`` (default) runs the examples and renders their output and figures;
    ``0`` renders the gallery pages without running anything (CI).
``SKEEGVID_DOCS_INTERSPHINX``
    ``auto`` (default): link to the other projects' documentation when their
    inventories can be had: a copy in ``docs/_intersphinx/<name>.inv`` is used
    first, otherwise the inventory is fetched when the project's host answers;
    a host that does not answer (no network) drops that project's links, with
    a message, instead of failing the build. ``1``: always fetch (a failed
    fetch is a warning, so ``-W`` fails). ``0``: no intersphinx links.
``SKEEGVID_EXAMPLE_SIZE``
    Passed on to the examples (``tiny``, ``default``, ``full``).
"""

from __future__ import annotations

import os
import re
import socket
import sys
from pathlib import Path
from urllib.parse import urlsplit

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))  # the checkout's skeegvid, installed or not
sys.path.insert(0, str(HERE / "_scripts"))  # method_refs: "method §N" links

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

from sphinx_gallery.sorting import ExplicitOrder  # noqa: E402

import skeegvid  # noqa: E402

project = "skeegvid"
author = "the skeegvid developers"
copyright = "the skeegvid developers, BSD-3-Clause"
release = skeegvid.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "method_refs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = ["_build", "_intersphinx", "generated/*.examples", "auto_examples/*.ipynb"]

# -- autodoc / autosummary / numpydoc ---------------------------------------
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"inherited-members": False, "member-order": "bysource"}
autodoc_typehints = "none"  # numpydoc's Parameters sections say the types
numpydoc_show_class_members = False  # the autosummary class template lists them
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True
numpydoc_xref_param_type = False
default_role = "literal"

# -- MyST (the user guide is markdown) ---------------------------------------
myst_enable_extensions = ["colon_fence", "dollarmath", "deflist"]
myst_heading_anchors = 3
suppress_warnings = ["myst.xref_missing"]

# -- sphinx-gallery ----------------------------------------------------------
RUN_GALLERY = os.environ.get("SKEEGVID_DOCS_GALLERY", "1") != "0"


def _examples_needing_missing_data() -> list[str]:
    """Examples that read BCI IV-2b when the data folder does not hold it."""
    from skeegvid.config import data_dir

    try:
        data_dir(subfolder="bciciv2b")
    except (FileNotFoundError, OSError):
        return ["plot_tlp_vs_plain_2b"]
    return []


_skip = _examples_needing_missing_data()
sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_(?!" + "|".join(_skip) + r")" if _skip else "/plot_",
    "ignore_pattern": r"__init__\.py|/_",
    "plot_gallery": RUN_GALLERY,
    "subsection_order": ExplicitOrder(
        [
            f"../examples/{name}"
            for name in (
                "getting_started",
                "pretraining",
                "evaluation",
                "deployment",
                "target_selection",
            )
        ]
    ),
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "reset_modules": ("matplotlib",),
    "show_memory": False,
    "matplotlib_animations": False,
    "reference_url": {"skeegvid": None},
    "backreferences_dir": "generated",
    "doc_module": ("skeegvid",),
    "min_reported_time": 5,
    "capture_repr": ("_repr_html_", "__repr__"),
}

# -- intersphinx (works offline: see the module docstring) -------------------
INTERSPHINX = {
    "python": "https://docs.python.org/3/",
    "numpy": "https://numpy.org/doc/stable/",
    "scipy": "https://docs.scipy.org/doc/scipy/",
    "sklearn": "https://scikit-learn.org/stable/",
    "skorch": "https://skorch.readthedocs.io/en/stable/",
    "braindecode": "https://braindecode.org/stable/",
    "mne": "https://mne.tools/stable/",
    "mne_lsl": "https://mne.tools/mne-lsl/stable/",
    "moabb": "https://moabb.neurotechx.com/docs/",
    "torch": "https://docs.pytorch.org/docs/stable/",
    "matplotlib": "https://matplotlib.org/stable/",
    "pandas": "https://pandas.pydata.org/docs/",
}
intersphinx_timeout = 10


def _host_answers(url: str, timeout: float = 3.0) -> bool:
    host = urlsplit(url).hostname
    try:
        socket.create_connection((host, 443), timeout=timeout).close()
    except OSError:
        return False
    return True


def _intersphinx_mapping(mode: str) -> dict:
    if mode == "0":
        return {}
    mapping, dropped = {}, []
    for name, url in INTERSPHINX.items():
        local = HERE / "_intersphinx" / f"{name}.inv"
        if local.is_file():
            mapping[name] = (url, str(local))
        elif mode == "1" or _host_answers(url):
            mapping[name] = (url, None)
        else:
            dropped.append(name)
    if dropped:
        print(
            "intersphinx: no inventory for " + ", ".join(dropped) + " (offline, and none in "
            "docs/_intersphinx/); references to them are plain text. "
            "SKEEGVID_DOCS_INTERSPHINX=1 makes a failed fetch an error."
        )
    return mapping


intersphinx_mapping = _intersphinx_mapping(os.environ.get("SKEEGVID_DOCS_INTERSPHINX", "auto"))

# -- HTML ---------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"skeegvid {release}"
html_theme_options = {
    "navbar_end": ["theme-switcher", "navbar-icon-links"],
    "show_toc_level": 2,
    "navigation_with_keys": False,
    "secondary_sidebar_items": ["page-toc", "sourcelink"],
}
html_show_sourcelink = False
html_context = {"default_mode": "light"}


# -- API pages: document what skeegvid defines, not what it inherits ---------
_SKORCH_HOOKS = re.compile(r"on_(train|epoch|batch|grad)_(begin|end)|on_grad_computed|initialize")


def _skip_foreign_member(app, what, name, obj, skip, options):
    """Skip methods inherited from scikit-learn, skorch, torch, MOABB, ...

    and the callbacks' skorch hooks (``on_epoch_end``, ...): skorch documents those.
    """
    if _SKORCH_HOOKS.fullmatch(name):
        return True
    if what in ("method", "attribute", "property", "class") and not name.startswith("_"):
        func = getattr(obj, "fget", obj)
        module = getattr(func, "__module__", None) or ""
        if not module.startswith("skeegvid"):
            return True
    return None  # the default rule: private and special names are skipped


def _strip_hub_section(app, what, name, obj, options, lines):
    """Drop the Hugging Face section braindecode appends to every model's docstring."""
    for i, line in enumerate(lines):
        if line.strip() == ".. rubric:: Hugging Face Hub integration":
            del lines[i:]
            break


def setup(app):
    app.connect("autodoc-skip-member", _skip_foreign_member)
    app.connect("autodoc-process-docstring", _strip_hub_section, priority=400)


# -- Measured results: benchmarks/ copied into docs/results/ at each build ----
def _collect_results() -> None:
    """Copy the benchmark README and the measured reports into ``docs/results/``.

    ``docs/benchmarks.md`` lists them with a glob, in the order of the prefixes.

    They live next to the benchmark scripts (the runs write them there); the
    copies make them pages of the user guide. Headings are made unique, and
    references to the study's method point to the method page.
    """

    import shutil

    out = HERE / "results"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    bench = ROOT / "benchmarks"
    results = bench / "results"
    pages = {"0_scripts": (bench / "README.md", "The benchmark scripts")}
    pages["1_measured"] = (results / "README.md", "What was measured, and how")
    for report in sorted(results.glob("*/report.md")):
        pages[f"2_{report.parent.name}"] = (report, f"Report: `{report.parent.name}`")
    for md in sorted(results.glob("*.md")):
        if md.name != "README.md":
            pages[f"3_{md.stem}"] = (md, None)
    if (results / "stage1_objectives" / "README.md").is_file():
        pages["4_stage1_objectives"] = (results / "stage1_objectives" / "README.md", None)
    spec = re.compile(r"SPEC §\d+(?:\s*[–-]\s*§?\d+)?(?:,\s*§\d+)*")
    for name, (src, title) in pages.items():
        text = src.read_text(encoding="utf-8")
        text = spec.sub("[the method](../method.md)", text)
        if title:
            text = re.sub(r"\A# .*", f"# {title}", text, count=1)
        for image in re.findall(r"\]\(([^)\s]+\.png)\)", text):
            if (src.parent / image).is_file():
                (out / name).mkdir(exist_ok=True)
                shutil.copy2(src.parent / image, out / name / Path(image).name)
                text = text.replace(f"]({image})", f"]({name}/{Path(image).name})")
        (out / f"{name}.md").write_text(text, encoding="utf-8")


_collect_results()
