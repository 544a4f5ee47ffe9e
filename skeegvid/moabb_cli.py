"""The ``skeegvid moabb-pipelines`` command: where the shipped MOABB pipelines are."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

__all__ = ["add_moabb_pipelines_parser", "run_moabb_pipelines_cli"]


def add_moabb_pipelines_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``moabb-pipelines`` sub-command to an ``argparse`` subparsers object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The sub-parser; its ``func`` is :func:`run_moabb_pipelines_cli`.
    """
    p = subparsers.add_parser(
        "moabb-pipelines",
        help="Print the folder of pipelines for moabb.benchmark, or copy it for editing.",
        description=(
            "Print the folder of skeegvid's pipeline files for moabb.benchmark(pipelines=...), "
            "or copy them to DIR for editing. Their epoch budget is read from "
            "$SKEEGVID_MOABB_MAX_EPOCHS."
        ),
    )
    p.add_argument("--copy", metavar="DIR", help="copy the pipeline files into DIR")
    p.add_argument("--force", action="store_true", help="overwrite files already in DIR")
    p.set_defaults(func=run_moabb_pipelines_cli)
    return p


def run_moabb_pipelines_cli(args) -> int:
    """Print the folder, or copy its files to ``args.copy``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        ``copy`` (a folder or None) and ``force``.

    Returns
    -------
    int
        0, or 1 when a file to copy already exists and ``force`` is not set.
    """
    from .moabb_benchmark import pipelines_folder

    folder = pipelines_folder()
    files = sorted(p for p in folder.iterdir() if p.suffix in (".py", ".yml", ".yaml"))
    if not args.copy:
        print(folder)
        return 0
    target = Path(args.copy)
    clashes = [f.name for f in files if (target / f.name).exists()]
    if clashes and not args.force:
        print(f"{target} already holds {', '.join(clashes)}; pass --force to overwrite them.")
        return 1
    target.mkdir(parents=True, exist_ok=True)
    for f in files:
        shutil.copy2(f, target / f.name)
    print(f"Copied {len(files)} files to {target}: {', '.join(f.name for f in files)}")
    print(f"Run them with moabb.benchmark(pipelines={str(target)!r}, ...).")
    return 0
