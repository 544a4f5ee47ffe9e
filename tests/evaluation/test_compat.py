"""The old flat module paths keep importing the same objects, with a DeprecationWarning."""

from __future__ import annotations

import argparse
import ast
import importlib
from pathlib import Path

import pytest

import skeegvid

OLD = {
    "skeegvid.protocols": {
        "data": ["load_dataset", "split_sessions"],
        "protocols": [
            "DEFAULT_SEEDS",
            "RESULT_COLUMNS",
            "leave_one_subject_out",
            "pooled_cross_session",
            "within_subject",
        ],
    },
    "skeegvid.baselines": {"baselines": ["WindowedClassifier", "make_csp_lda", "make_ts_lr"]},
    "skeegvid.benchmark": {
        "runner": [
            "ANCHORS",
            "BUDGETS",
            "DEFAULT_MODELS",
            "NETWORKS",
            "PROTOCOLS",
            "make_estimator",
            "run_benchmark",
        ],
        "results": ["EXTRA_COLUMNS", "KEY", "NA"],
        "report": ["make_report"],
        "study": [
            "STUDY_POOLED",
            "STUDY_POOLED_GAIN",
            "STUDY_SUBJECTWISE",
            "study_gain",
            "study_reference",
        ],
    },
}


#: The six old modules -> {new home: names}.
HOMES = {
    **{
        old: {f"skeegvid.evaluation.{new}": names for new, names in homes.items()}
        for old, homes in OLD.items()
    },
    "skeegvid.segmenters": {
        "skeegvid.selection.segmenters": [
            "ClassicalSegmenter",
            "SAMSegmenter",
            "Segmenter",
            "check_image",
        ]
    },
    "skeegvid.plot_selection": {"skeegvid.selection.plot": ["plot_selection"]},
    "skeegvid.checkpoint": {"skeegvid.callbacks": ["TrainingCheckpoint"]},
}


@pytest.mark.parametrize("old", sorted(HOMES))
def test_old_paths_give_the_new_objects_and_warn_with_the_new_home(old):
    module = importlib.import_module(old)
    for new, names in HOMES[old].items():
        home = importlib.import_module(new)
        for name in names:
            with pytest.warns(DeprecationWarning, match=rf"{old} is deprecated.*from {new} "):
                obj = getattr(module, name)
            assert obj is getattr(home, name), (old, name)
            assert name in module.__all__, (old, name)


def test_the_warning_points_at_the_importing_line():
    with pytest.warns(DeprecationWarning) as record:
        from skeegvid.checkpoint import TrainingCheckpoint  # noqa: F401
    assert record[0].filename == __file__


def _imported_modules(path: Path, package: Path):
    """Absolute names of the modules (and ``from m import name`` targets) ``path`` imports."""
    parts = ["skeegvid", *path.relative_to(package).with_suffix("").parts]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = ".".join(parts[: -node.level])
                base = f"{anchor}.{base}" if base else anchor
            yield base
            yield from (f"{base}.{alias.name}" for alias in node.names)


def test_internal_code_imports_only_the_real_homes():
    package = Path(skeegvid.__file__).parent
    for path in sorted(package.rglob("*.py")):
        if path.parent == package and f"skeegvid.{path.stem}" in HOMES:
            continue  # the old modules themselves
        used = set(_imported_modules(path, package)) & set(HOMES)
        assert not used, f"{path.relative_to(package)} imports {sorted(used)}"


def test_old_benchmark_parser_still_plugs_into_argparse():
    from skeegvid import cli
    from skeegvid.benchmark import add_benchmark_parser, run_benchmark_cli

    assert add_benchmark_parser is cli.add_benchmark_parser
    assert run_benchmark_cli is cli.run_benchmark_cli

    parser = argparse.ArgumentParser()
    add_benchmark_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["benchmark", "--dataset", "sim", "--report-only"])
    assert args.func is run_benchmark_cli and args.dataset == "sim"


def test_package_names_load_lazily():
    import skeegvid.evaluation as evaluation
    from skeegvid.evaluation.runner import run_benchmark

    assert evaluation.run_benchmark is run_benchmark
    assert set(evaluation.__all__) <= set(dir(evaluation))
    with pytest.raises(AttributeError):
        evaluation.no_such_name  # noqa: B018
