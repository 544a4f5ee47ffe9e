"""The pre-``evaluation/`` module paths keep importing the same objects."""

from __future__ import annotations

import argparse
import importlib

import pytest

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


@pytest.mark.parametrize("old", sorted(OLD))
def test_old_paths_re_export_the_new_objects(old):
    module = importlib.import_module(old)
    for new, names in OLD[old].items():
        home = importlib.import_module(f"skeegvid.evaluation.{new}")
        for name in names:
            assert getattr(module, name) is getattr(home, name), (old, name)
            assert name in module.__all__, (old, name)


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
