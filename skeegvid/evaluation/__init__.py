"""Evaluation: the study's protocols, the classical anchors, the benchmark and its report.

The data flow, one way::

    data        load_dataset, split_sessions    trials, labels, sessions
      -> protocols  pooled_cross_session, ...      folds; fit on training side; rows
      -> grid       make_estimator                  one run's Pipeline (model, arm, budget)
      -> runner     run_benchmark                   the grid; resumable results.csv
      -> report     make_report                    report.md, claims, gains.png

Modules, one job each:

- :mod:`~skeegvid.evaluation.data` — datasets to ``(X, y, metadata)`` and the
  training/evaluation session split;
- :mod:`~skeegvid.evaluation.protocols` — pooled cross-session,
  within-subject and leave-one-subject-out, at window and trial level;
- :mod:`~skeegvid.evaluation.baselines` — TS+LR and CSP+LDA, per trial or
  per window (:class:`WindowedClassifier`);
- :mod:`~skeegvid.evaluation.grid` — the model grid (:data:`NETWORKS`,
  :data:`ANCHORS`, :data:`BUDGETS`, the arms) and :func:`make_estimator`;
- :mod:`~skeegvid.evaluation.runner` — :func:`run_benchmark`;
- :mod:`~skeegvid.evaluation.results` — the results file's columns, run key,
  reading and appending;
- :mod:`~skeegvid.evaluation.report` — :func:`make_report`, with its tables in
  :mod:`~skeegvid.evaluation.report_tables` and each table's recipe from
  :mod:`~skeegvid.evaluation.recipes`;
- :mod:`~skeegvid.evaluation.gains_figure` — the report's figure of the
  paired Stage 1 change per backbone;
- :mod:`~skeegvid.evaluation.claims` — the study's claims as paired tests,
  judged at the unit of replication (:mod:`~skeegvid.evaluation.replication`:
  cluster bootstrap, t-test on the cluster means, the fits each rests on)
  and tabled per recipe by :mod:`~skeegvid.evaluation.claims_table`;
- :mod:`~skeegvid.evaluation.study` — the study's published numbers
  (package data ``study_results.json``).

The ``skeegvid benchmark`` command (:mod:`skeegvid.cli`) drives the runner
and the report. Names load on first use, so ``import skeegvid.evaluation``
stays light.
"""

from __future__ import annotations

import importlib

__all__ = [
    "ANCHORS",
    "BUDGETS",
    "NETWORKS",
    "RESULT_COLUMNS",
    "STAGE1_DATA",
    "WindowedClassifier",
    "fit_set",
    "leave_one_subject_out",
    "load_dataset",
    "make_csp_lda",
    "make_estimator",
    "make_report",
    "make_ts_lr",
    "pooled_cross_session",
    "run_benchmark",
    "split_sessions",
    "study_gain",
    "study_reference",
    "within_subject",
]

_HOME = {
    "load_dataset": "data",
    "split_sessions": "data",
    "RESULT_COLUMNS": "protocols",
    "STAGE1_DATA": "semisupervised",
    "fit_set": "semisupervised",
    "pooled_cross_session": "protocols",
    "within_subject": "protocols",
    "leave_one_subject_out": "protocols",
    "WindowedClassifier": "baselines",
    "make_ts_lr": "baselines",
    "make_csp_lda": "baselines",
    "ANCHORS": "grid",
    "BUDGETS": "grid",
    "NETWORKS": "grid",
    "make_estimator": "grid",
    "run_benchmark": "runner",
    "make_report": "report",
    "study_gain": "study",
    "study_reference": "study",
}


def __getattr__(name: str):
    if name in _HOME:
        return getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted({*globals(), *__all__})
