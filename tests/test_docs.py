"""The documentation: every public name has an API page, with a numpydoc docstring.

Sphinx is not run here (``sphinx-build -W`` does that, in ``.ci/run``): the
test reads ``docs/api.rst`` and checks each public name against it, then
validates the docstrings with ``numpydoc.validate``.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import re
from pathlib import Path
from typing import Protocol

import pytest

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api.rst"

#: Packages and modules whose ``__all__`` is the public API.
PUBLIC = [
    "skeegvid",
    "skeegvid.labels",
    "skeegvid.preprocessing",
    "skeegvid.selection",
    "skeegvid.datasets",
    "skeegvid.evaluation",
    "skeegvid.online",
    "skeegvid.persistence",
    "skeegvid.callbacks",
    "skeegvid.decisions",
    "skeegvid.config",
    "skeegvid.plotting",
]
#: numpydoc checks: a docstring; every parameter documented and no unknown
#: one; a Returns section for functions and methods that return something.
CHECKS = {"GL08", "PR01", "PR02", "RT01"}
#: Also checked for the public estimators and their methods: each parameter has a
#: description (a bare ``name : type`` line passes PR01 and says nothing).
ESTIMATOR_CHECKS = CHECKS | {"PR07"}
#: skorch's callback hooks: not shown on the API pages (docs/conf.py skips them).
_SKORCH_HOOKS = {
    f"on_{when}_{edge}" for when in ("train", "epoch", "batch", "grad") for edge in ("begin", "end")
} | {"on_grad_computed", "initialize"}


def _documented() -> set[str]:
    """Full names listed in docs/api.rst (autosummary entries and py:data)."""
    names, module, in_summary = set(), "", False
    for line in API.read_text().splitlines():
        if m := re.match(r"\.\. currentmodule:: (\S+)", line):
            module, in_summary = m.group(1), False
        elif line.startswith(".. autosummary::"):
            in_summary = True
        elif m := re.match(r"\.\. py:data:: (\S+)", line):
            names.add(m.group(1))
            in_summary = False
        elif in_summary and (m := re.match(r"   ([A-Za-z_][\w.]*)\s*$", line)):
            names.add(f"{module}.{m.group(1)}")
        elif in_summary and line and not line.startswith(" "):
            in_summary = False
    return names


def _resolve(name: str):
    module, _, attr = name.rpartition(".")
    while module:
        try:
            obj = importlib.import_module(module)
            break
        except ImportError:
            module, _, head = module.rpartition(".")
            attr = f"{head}.{attr}"
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def _public_names():
    for module in PUBLIC:
        mod = importlib.import_module(module)
        for name in mod.__all__:
            yield module, name


def test_every_public_name_has_an_api_page():
    documented = _documented()
    objects = [_resolve(n) for n in documented]
    missing = []
    for module, name in _public_names():
        if f"{module}.{name}" in documented:
            continue
        obj = getattr(importlib.import_module(module), name)
        # re-exports (skeegvid.CandidateSelector = skeegvid.selection.CandidateSelector)
        if (inspect.isclass(obj) or inspect.isfunction(obj)) and any(obj is o for o in objects):
            continue
        missing.append(f"{module}.{name}")
    assert not missing, f"no API page for {missing}: add them to docs/api.rst"


def test_api_pages_name_real_objects():
    for name in _documented():
        _resolve(name)  # raises if docs/api.rst lists a name that does not exist


def _api_objects():
    """(path for numpydoc, object, kind) of every documented class, function and method."""
    seen = set()
    for name in sorted(_documented()):
        obj = _resolve(name)
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue
        if not obj.__module__.startswith("skeegvid"):
            continue  # EEGNetv4 is braindecode's EEGNet
        path = f"{obj.__module__}.{obj.__qualname__}"
        if path in seen:
            continue
        seen.add(path)
        yield path, obj, "class" if inspect.isclass(obj) else "function"
        if not inspect.isclass(obj):
            continue
        # the methods an API page shows: public ones defined in skeegvid (see docs/conf.py)
        for klass in obj.__mro__:
            if not klass.__module__.startswith("skeegvid"):
                continue
            for mname, member in vars(klass).items():
                if mname.startswith("_") or isinstance(member, property):
                    continue
                if mname in _SKORCH_HOOKS:
                    continue  # a callback's hooks are skorch's protocol, documented there
                func = getattr(member, "__func__", member)
                if inspect.isfunction(func) and (key := f"{path}.{mname}") not in seen:
                    seen.add(key)
                    yield f"{path}.{mname}", func, "method"


#: Known gaps, each with its reason (none today).
_KNOWN_GAPS: dict[str, str] = {}


def _is_estimator(path: str) -> bool:
    """A scikit-learn estimator class of skeegvid's, or one of its methods."""
    from sklearn.base import BaseEstimator

    obj = _resolve(path)
    if not inspect.isclass(obj):
        obj = _resolve(path.rpartition(".")[0])
    return inspect.isclass(obj) and issubclass(obj, BaseEstimator)


def _errors(path, obj, kind):
    from numpydoc.validate import validate

    result = validate(path)
    checks = ESTIMATOR_CHECKS if _is_estimator(path) else CHECKS
    errors = [(code, msg) for code, msg in result["errors"] if code in checks]
    if path in _KNOWN_GAPS:
        errors = [e for e in errors if e[0] not in ("PR01", "RT01")]
    if kind == "class":
        errors = [e for e in errors if e[0] != "RT01"]
        if isinstance(obj, type) and Protocol in getattr(obj, "__mro__", ()):
            errors = [e for e in errors if e[0] != "PR01"]  # a protocol has no parameters
        if dataclasses.is_dataclass(obj):
            # a dataclass's fields are its parameters: an Attributes section may list them
            doc = inspect.getdoc(obj) or ""
            listed = set(re.findall(r"^(\w[\w, ]*?) :", doc, flags=re.M))
            listed = {n.strip() for group in listed for n in group.split(",")}
            fields = {f.name for f in dataclasses.fields(obj)}
            errors = [e for e in errors if not (e[0] == "PR01" and fields <= listed)]
    elif kind == "method" and obj.__name__ in ("fit", "partial_fit"):
        errors = [e for e in errors if e[0] != "RT01" or "self" not in (obj.__doc__ or "")]
    return errors


def test_docstrings_are_numpydoc():
    failures = []
    for path, obj, kind in _api_objects():
        failures += [f"{path}: {code} {msg}" for code, msg in _errors(path, obj, kind)]
    assert not failures, "numpydoc docstring errors:\n" + "\n".join(failures)


def test_docs_build_configuration():
    """The docs extra, the CI switches and the README's build command agree."""
    import tomllib

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    docs = {re.split(r"[<>=!\[ ]", r)[0] for r in extras["optional-dependencies"]["docs"]}
    assert {"sphinx", "pydata-sphinx-theme", "numpydoc", "sphinx-gallery", "myst-parser"} <= docs
    pins = (ROOT / "requirements" / "constraints.txt").read_text()
    for package in docs:
        assert re.search(rf"^{package}==", pins, flags=re.M | re.I), f"{package} not pinned"
    conf = (ROOT / "docs" / "conf.py").read_text()
    assert "SKEEGVID_DOCS_GALLERY" in conf and "SKEEGVID_DOCS_INTERSPHINX" in conf
    assert "sphinx-build -W -b html docs docs/_build/html" in (ROOT / "README.md").read_text()
    assert "SKEEGVID_DOCS_GALLERY=0" in (ROOT / ".ci" / "run").read_text()


@pytest.mark.parametrize("page", sorted((ROOT / "docs").glob("*.md")), ids=lambda p: p.name)
def test_user_guide_does_not_cite_spec(page):
    """The user guide cites the method page, never the unshipped spec file."""
    assert "SPEC" not in page.read_text()


def _method_refs():
    spec = importlib.util.spec_from_file_location(
        "method_refs", ROOT / "docs" / "_scripts" / "method_refs.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_method_citations_become_links():
    link = _method_refs().link_citations
    assert link("(method §6)") == "(method :ref:`§6 <method-6>`)"
    assert link("method §5, §7 and §9–§10.") == (
        "method :ref:`§5 <method-5>`, :ref:`§7 <method-7>` and "
        ":ref:`§9 <method-9>`–:ref:`§10 <method-10>`."
    )
    assert link("method §3, step 2") == "method :ref:`§3 <method-3>`, step 2"
    assert link("SPEC §6, method §N, §6 alone") == "SPEC §6, method §N, §6 alone"


def test_every_cited_method_section_exists():
    """Each "method §N" in the package's docstrings has a heading "N. ..." in docs/method.md."""
    refs = _method_refs()
    headings = set(re.findall(r"^##\s+(\d+)\.\s", (ROOT / "docs" / "method.md").read_text(), re.M))
    cited = set()
    for path in (ROOT / "skeegvid").rglob("*.py"):
        for match in refs.CITATION.finditer(path.read_text(encoding="utf-8")):
            cited |= set(refs.SECTION.findall(match[1]))
    assert cited and cited <= headings, sorted(cited - headings)
