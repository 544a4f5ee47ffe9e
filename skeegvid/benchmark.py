"""The benchmark runner and report: moved to :mod:`skeegvid.evaluation` and :mod:`skeegvid.cli`.

Deprecated: ``skeegvid.benchmark`` still gives its old names, each with a
DeprecationWarning naming its new home (see :mod:`skeegvid._compat`).
``python -m skeegvid.benchmark ...`` forwards to ``skeegvid benchmark ...``.
"""

from __future__ import annotations

from ._compat import moved_names

_HOMES = {
    "add_benchmark_parser": "skeegvid.cli",
    "run_benchmark_cli": "skeegvid.cli",
    "load_dataset": "skeegvid.evaluation.data",
    "RESULT_COLUMNS": "skeegvid.evaluation.protocols",
    "leave_one_subject_out": "skeegvid.evaluation.protocols",
    "pooled_cross_session": "skeegvid.evaluation.protocols",
    "within_subject": "skeegvid.evaluation.protocols",
    "make_report": "skeegvid.evaluation.report",
    "EXTRA_COLUMNS": "skeegvid.evaluation.results",
    "KEY": "skeegvid.evaluation.results",
    "NA": "skeegvid.evaluation.results",
    "ANCHORS": "skeegvid.evaluation.runner",
    "BUDGETS": "skeegvid.evaluation.runner",
    "DEFAULT_MODELS": "skeegvid.evaluation.runner",
    "NETWORKS": "skeegvid.evaluation.runner",
    "PROTOCOLS": "skeegvid.evaluation.runner",
    "make_estimator": "skeegvid.evaluation.runner",
    "run_benchmark": "skeegvid.evaluation.runner",
    "STUDY_POOLED": "skeegvid.evaluation.study",
    "STUDY_POOLED_GAIN": "skeegvid.evaluation.study",
    "STUDY_SUBJECTWISE": "skeegvid.evaluation.study",
    "study_gain": "skeegvid.evaluation.study",
    "study_reference": "skeegvid.evaluation.study",
}
__all__ = sorted(_HOMES)
__getattr__ = moved_names(__name__, _HOMES)


def __dir__():
    return __all__


if __name__ == "__main__":  # pragma: no cover
    import sys
    import warnings

    from .cli import main

    warnings.warn(
        "python -m skeegvid.benchmark is deprecated: run `skeegvid benchmark` "
        "(or `python -m skeegvid benchmark`).",
        DeprecationWarning,
        stacklevel=1,
    )

    raise SystemExit(main(["benchmark", *sys.argv[1:]]))
