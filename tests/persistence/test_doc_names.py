"""Every ``skeegvid.<name>`` that docs/online.md and the command-line help mention exists
(issue 37: the docs said "written by skeegvid.save" when only skeegvid.persistence.save did).
"""

from __future__ import annotations

import argparse
import importlib
import re
from pathlib import Path

import pytest

from skeegvid.cli import build_parser

DOCS = Path(__file__).parents[2] / "docs" / "online.md"
_NAME = re.compile(r"\bskeegvid(?:\.[A-Za-z_][A-Za-z0-9_]*)+")
_FILES = {"skeegvid.json"}  # the manifest's file name, not a Python name


def _help_texts() -> str:
    parser = build_parser()
    texts = [parser.format_help()]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            texts += [sub.format_help() for sub in action.choices.values()]
    return "\n".join(texts)


def _names(text: str) -> set[str]:
    return {n.rstrip(".") for n in _NAME.findall(text)} - _FILES


def _resolve(name: str):
    """Import ``name`` as ``a.b.c``: the longest importable module, then attributes."""
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(name)


NAMES = sorted(_names(DOCS.read_text()) | _names(_help_texts()))


def test_the_docs_and_help_name_save_and_load():
    assert {"skeegvid.save", "skeegvid.load"} <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_every_name_in_the_online_docs_and_help_exists(name):
    _resolve(name)


def test_top_level_save_and_load_are_the_persistence_functions():
    import skeegvid
    from skeegvid import persistence

    assert skeegvid.save is persistence.save and skeegvid.load is persistence.load
    assert {"save", "load"} <= set(skeegvid.__all__)
