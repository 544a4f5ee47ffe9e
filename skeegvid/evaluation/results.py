"""The benchmark's results file: its columns, the run key, reading and appending.

``<out>/results.csv`` holds one row per protocol row (:data:`RESULT_COLUMNS`
of :mod:`~skeegvid.evaluation.protocols`, then :data:`EXTRA_COLUMNS`); rows
are appended as each run ends, and ``results.json`` mirrors the file. The
runner skips a run whose :data:`KEY` is already in the file (resume); the
report reads the same file. Each runner call also appends its arguments and
the machine to ``<out>/invocations.jsonl``.
"""

from __future__ import annotations

import json
import os
import platform
import sys
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from .protocols import RESULT_COLUMNS

__all__ = ["EXTRA_COLUMNS", "KEY", "NA", "OBJECTIVES", "fmt_fraction", "full_seeds"]

#: The columns that identify one run (a finished run is skipped on resume).
KEY = [
    "dataset",
    "protocol",
    "model",
    "pretrain",
    "seed",
    "lambda_cls",
    "predictor",
    "objective",
    "stage1_data",
    "label_fraction",
    "fold",
    "budget",
]
#: Columns the runner adds after :data:`RESULT_COLUMNS`.
EXTRA_COLUMNS = [
    "lambda_cls",
    "predictor",
    "objective",
    "fold",
    "budget",
    "max_epochs",
    "patience",
    "device",
]
#: Placeholder of ``lambda_cls``/``predictor``/``objective`` where they do not apply.
NA = "-"
#: Stage 1 objectives: every term (``lambda_cls=0`` in it is latent-only), or CE only.
OBJECTIVES = ("full", "ce")
FULL = "full"


def _fmt_lambda(value) -> str:
    """``lambda_cls`` as written in the file (``"0.1"``; :data:`NA` stays)."""
    return NA if value is None or value == NA else f"{float(value):g}"


def _read_results(path: Path) -> pd.DataFrame:
    """Every row of a results file (an empty frame with the columns if there is none)."""
    if not path.is_file() or path.stat().st_size == 0:
        return pd.DataFrame(columns=[*RESULT_COLUMNS, *EXTRA_COLUMNS])
    # keep_default_na=False: "n/a" (the anchors' pretrain label) must stay a string.
    frame = pd.read_csv(
        path,
        dtype={
            "subject": str,
            "fold": str,
            "lambda_cls": str,
            "predictor": str,
            "pretrain": str,
            "objective": str,
            "stage1_data": str,
            "budget": str,
        },
        keep_default_na=False,
        na_values=[""],
    )
    # Files of older layouts (or written by hand) lack some columns or leave them
    # empty: Stage 1 settings read as not applying (NA; a TLP run's objective is
    # then the full one, as before the objective ablation), no budget as "", the
    # unlabelled-EEG options as the study's.
    for column, default in [
        ("lambda_cls", NA),
        ("predictor", NA),
        ("objective", NA),
        ("budget", ""),
        ("stage1_data", "train"),
        ("label_fraction", 1.0),
    ]:
        frame[column] = frame[column].fillna(default) if column in frame else default
    frame.loc[(frame["pretrain"] == "yes") & (frame["objective"] == NA), "objective"] = FULL
    if "n_labeled_trials" not in frame:
        frame["n_labeled_trials"] = frame["n_train_trials"]
    frame["n_labeled_trials"] = frame["n_labeled_trials"].fillna(frame["n_train_trials"])
    frame["label_fraction"] = [fmt_fraction(v) for v in frame["label_fraction"]]
    # A run written twice (two queues that both planned it before either wrote it)
    # must count once in every pairing.
    # (Files of older layouts may lack some key columns: compare on those present.)
    subset = [c for c in (*KEY, "subject") if c in frame]
    return frame.drop_duplicates(subset=subset, keep="first", ignore_index=True)


def fmt_fraction(value) -> str:
    """``label_fraction`` as written in the key (``"0.25"``, ``"1"``)."""
    return f"{float(value):g}"


def select_rows(frame: pd.DataFrame, **match) -> pd.DataFrame:
    """The rows of ``frame`` whose columns equal ``match`` (compared as strings)."""
    mask = pd.Series(True, index=frame.index)
    for column, value in match.items():
        mask &= frame[column].astype(str) == str(value)
    return frame[mask]


def _done_keys(frame: pd.DataFrame) -> set[tuple[str, ...]]:
    """The :data:`KEY` of every run in ``frame``, as tuples of strings."""
    if frame.empty:
        return set()
    return set(_keys(frame))


def _keys(frame: pd.DataFrame) -> list[tuple[str, ...]]:
    """The :data:`KEY` of each row of ``frame``, as tuples of strings (in row order)."""
    return [tuple(str(v) for v in row) for row in frame[KEY].itertuples(index=False)]


def _append(path: Path, rows: pd.DataFrame) -> int:
    """Append ``rows`` to the CSV (header only for a new file) and rewrite its JSON mirror.

    Rows of a run already in the file are dropped, not appended: two
    invocations on the same ``out`` folder may both plan a run before either
    writes it, and the second result must not count twice.

    Returns
    -------
    int
        The number of rows appended.
    """
    columns = [*RESULT_COLUMNS, *EXTRA_COLUMNS]
    rows = rows.reindex(columns=columns)
    existing = _read_results(path).reindex(columns=columns)  # older layouts: NaN keys
    done = _done_keys(existing)
    if done:
        # compared as _read_results would read them back (label_fraction 1.0 -> "1")
        as_read = rows.assign(label_fraction=[fmt_fraction(v) for v in rows["label_fraction"]])
        rows = rows[[key not in done for key in _keys(as_read)]]
    if rows.empty:
        return 0
    n_new = len(rows)
    new = not path.is_file() or path.stat().st_size == 0
    if not new and pd.read_csv(path, nrows=0).columns.tolist() != columns:
        # a file of an older layout: rewrite it whole in the current columns
        rows = pd.concat([existing, rows])
        rows.to_csv(path, index=False)
    else:
        rows.to_csv(path, mode="a", header=new, index=False)
    everything = _read_results(path)
    everything.to_json(path.with_suffix(".json"), orient="records", indent=1)
    return n_new


def _machine() -> dict:
    """Host, platform, CPU and torch/CUDA versions, recorded with each invocation."""
    info = {
        "host": platform.node(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
    }
    try:
        import torch

        info["torch"] = torch.__version__
        info["cuda"] = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
    except Exception:  # pragma: no cover - torch always installed here
        pass
    return info


def _log_invocation(path: Path, fields: dict) -> None:
    """Append one JSON line: the time, ``sys.argv``, ``fields`` and :func:`_machine`."""
    record = {
        "time": datetime.now(UTC).isoformat(timespec="seconds"),
        "argv": sys.argv,
        **fields,
        "machine": _machine(),
    }
    with open(path, "a") as fh:
        fh.write(json.dumps(record) + "\n")


def full_seeds(group: pd.DataFrame, n_folds: float | None = None) -> pd.Series:
    """Which seeds of one arm hold all its subjects (folds) so far (a boolean mask).

    A subject-wise protocol's seed is the mean over its subjects (folds): a
    seed that so far holds fewer subjects than the protocol has would average
    other folds, so it stays out of any mean over seeds (its folds still enter
    every (seed, subject) paired statistic). Rows without a subject count
    (pooled) are all full.

    Parameters
    ----------
    group : DataFrame
        One row per seed of one arm, with an ``n_subjects`` column.
    n_folds : float, optional
        The number of subjects (folds) a complete seed holds: the most any arm
        of the same protocol holds. Without it, the arm's own most complete
        seed is the reference, so an arm whose only seed is partial would count
        as complete.

    Returns
    -------
    Series of bool
    """
    n_sub = group["n_subjects"] if "n_subjects" in group else pd.Series(np.nan, group.index)
    if n_sub.isna().all():
        return pd.Series(True, group.index)
    reference = n_sub.max() if n_folds is None or pd.isna(n_folds) else n_folds
    return n_sub >= reference
