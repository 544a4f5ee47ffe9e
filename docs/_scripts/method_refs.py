"""Sphinx extension: "method §N" in docstrings links to section N of the method page.

The docstrings cite the method page's numbered sections as plain text
("method §6", "method §5, §7", "method §9–§10"). This extension gives each
heading "N. ..." of ``docs/method.md`` the label ``method-N`` and turns every
cited §N into ``:ref:`§N <method-N>```, so the API pages link to the section.
"""

from __future__ import annotations

import re

from docutils import nodes

#: "method " then one or more section numbers joined by commas, "and", "or" or a dash.
CITATION = re.compile(r"\bmethod (§\d+(?:(?:,\s*|\s+and\s+|\s+or\s+|\s*[–-]\s*)§\d+)*)")
SECTION = re.compile(r"§(\d+)")
HEADING = re.compile(r"(\d+)\.\s")
PAGE = "method"


def link_citations(line: str) -> str:
    """Rewrite the "method §N" citations of one docstring line as cross-references.

    Parameters
    ----------
    line : str
        A line of reStructuredText.

    Returns
    -------
    str
        The line, each cited ``§N`` a ``:ref:`` to the label ``method-N``.
    """

    def refs(match: re.Match) -> str:
        linked = SECTION.sub(lambda n: f":ref:`§{n.group(1)} <{PAGE}-{n.group(1)}>`", match[1])
        return f"method {linked}"

    return CITATION.sub(refs, line)


def _process_docstring(app, what, name, obj, options, lines) -> None:
    lines[:] = [link_citations(line) for line in lines]


def _label_sections(app, doctree) -> None:
    """Label the method page's numbered headings ``method-N`` (std domain labels)."""
    if app.env.docname != PAGE:
        return
    std = app.env.domains["std"]
    for section in doctree.findall(nodes.section):
        title = section[0].astext() if len(section) else ""
        match = HEADING.match(title)
        if match and section["ids"]:
            label = f"{PAGE}-{match[1]}"
            std.anonlabels[label] = (PAGE, section["ids"][0])
            std.labels[label] = (PAGE, section["ids"][0], title)


def setup(app):
    """Register the two hooks."""
    app.connect("autodoc-process-docstring", _process_docstring, priority=600)
    app.connect("doctree-read", _label_sections)
    return {"parallel_read_safe": False, "parallel_write_safe": True}
