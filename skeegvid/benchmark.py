"""The benchmark runner and report: moved to :mod:`skeegvid.evaluation`.

The code now lives in :mod:`skeegvid.evaluation.runner` (the model grid and
:func:`run_benchmark`), :mod:`skeegvid.evaluation.results` (the results
file), :mod:`skeegvid.evaluation.report` (:func:`make_report`) and
:mod:`skeegvid.evaluation.study` (the study's numbers); this module
re-exports their public names so that old imports keep working. The
``benchmark`` sub-command's parser (:func:`add_benchmark_parser`,
:func:`run_benchmark_cli`) is in :mod:`skeegvid.cli`; ``python -m
skeegvid.benchmark ...`` forwards to ``skeegvid benchmark ...``.
"""

from __future__ import annotations

from .cli import add_benchmark_parser, run_benchmark_cli
from .evaluation.data import load_dataset
from .evaluation.protocols import (
    RESULT_COLUMNS,
    leave_one_subject_out,
    pooled_cross_session,
    within_subject,
)
from .evaluation.report import make_report
from .evaluation.results import EXTRA_COLUMNS, KEY, NA
from .evaluation.runner import (
    ANCHORS,
    BUDGETS,
    DEFAULT_MODELS,
    NETWORKS,
    PROTOCOLS,
    make_estimator,
    run_benchmark,
)
from .evaluation.study import (
    STUDY_POOLED,
    STUDY_POOLED_GAIN,
    STUDY_SUBJECTWISE,
    study_gain,
    study_reference,
)

__all__ = [
    "ANCHORS",
    "BUDGETS",
    "DEFAULT_MODELS",
    "EXTRA_COLUMNS",
    "KEY",
    "NA",
    "NETWORKS",
    "PROTOCOLS",
    "RESULT_COLUMNS",
    "STUDY_POOLED",
    "STUDY_POOLED_GAIN",
    "STUDY_SUBJECTWISE",
    "add_benchmark_parser",
    "leave_one_subject_out",
    "load_dataset",
    "make_estimator",
    "make_report",
    "pooled_cross_session",
    "run_benchmark",
    "run_benchmark_cli",
    "study_gain",
    "study_reference",
    "within_subject",
]


if __name__ == "__main__":  # pragma: no cover
    import sys

    from .cli import main

    raise SystemExit(main(["benchmark", *sys.argv[1:]]))
