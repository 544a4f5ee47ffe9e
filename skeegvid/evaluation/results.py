"""The benchmark's results file: its columns, the run key, reading and appending.

``<out>/results.csv`` holds one row per protocol row (:data:`RESULT_COLUMNS`
of :mod:`~skeegvid.evaluation.protocols`, then :data:`EXTRA_COLUMNS`); rows
are appended as each run ends, and ``results.json`` mirrors the file. The
runner skips a run whose :data:`KEY` is already in the file (resume); the
report reads the same file. Each runner call also appends its arguments, the
package versions, the thread count and the machine to
``<out>/invocations.jsonl``; each row carries the versions and threads of the
process that fitted it.

Only one invocation writes a folder at a time (:func:`folder_lock`); each
append is one ``write`` of whole rows, and the rewrite of a file of an older
layout goes through a temporary file and :func:`os.replace`, so an
interruption never leaves a half-written file. A header repeated inside the
file (two writers of an older version) is skipped with a warning.
"""

from __future__ import annotations

import fcntl
import io
import json
import os
import platform
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from .._provenance import provenance
from .protocols import RESULT_COLUMNS

__all__ = [
    "EXTRA_COLUMNS",
    "KEY",
    "NA",
    "OBJECTIVES",
    "FolderLockedError",
    "fmt_fraction",
    "fmt_lambda",
    "folder_lock",
    "full_seeds",
    "read_results",
    "versions_text",
]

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
    "early_stopped",
    "threads",
    "versions",
    "host",
]
#: Placeholder of ``lambda_cls``/``predictor``/``objective`` where they do not apply.
NA = "-"
#: Stage 1 objectives: every term (``lambda_cls=0`` in it is latent-only), or CE only.
OBJECTIVES = ("full", "ce")
FULL = "full"


#: The lock file :func:`folder_lock` holds in an output folder.
LOCK_FILE = ".skeegvid-lock"


def fmt_lambda(value) -> str:
    """Return ``lambda_cls`` as written in the file (``"0.1"``; :data:`NA` stays).

    Parameters
    ----------
    value : float, str or None

    Returns
    -------
    str
    """
    return NA if value is None or value == NA else f"{float(value):g}"


def _csv_text(path: Path) -> str:
    """The file's text without the header lines repeated inside it (warned about)."""
    text = path.read_text()
    header, sep, body = text.partition("\n")
    if not sep or f"\n{header}\n" not in f"\n{body}\n":
        return text
    lines = body.split("\n")
    kept = [line for line in lines if line != header]
    warnings.warn(
        f"{path} repeats its header {len(lines) - len(kept)} time(s) (two writers at once, "
        "before the folder lock); the repeated header lines are skipped.",
        UserWarning,
        stacklevel=3,
    )
    return header + "\n" + "\n".join(kept)


def read_results(path: Path) -> pd.DataFrame:
    """Return every row of a results file, its optional columns filled and typed.

    Parameters
    ----------
    path : path-like
        A ``results.csv``.

    Returns
    -------
    DataFrame
        An empty frame with the columns if there is no file; a run written
        twice counts once.
    """
    path = Path(path)
    if not path.is_file() or path.stat().st_size == 0:
        return pd.DataFrame(columns=[*RESULT_COLUMNS, *EXTRA_COLUMNS])
    # keep_default_na=False: "n/a" (the anchors' pretrain label) must stay a string.
    frame = pd.read_csv(
        io.StringIO(_csv_text(path)),
        dtype={
            "subject": str,
            "fold": str,
            "lambda_cls": str,
            "predictor": str,
            "pretrain": str,
            "objective": str,
            "stage1_data": str,
            "budget": str,
            "versions": str,
            "host": str,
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


_fmt_lambda = fmt_lambda  # the names other modules imported before they were public
_read_results = read_results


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

    Rows of a run already in the file are dropped, not appended: the second
    result of a run must not count twice. The rows go in one ``write`` of an
    ``O_APPEND`` file; a file of an older layout is rewritten whole through a
    temporary file in the same folder and :func:`os.replace`, so a kill at
    any moment leaves the old file or the new one, never a truncated one.

    Returns
    -------
    int
        The number of rows appended.
    """
    columns = [*RESULT_COLUMNS, *EXTRA_COLUMNS]
    rows = rows.reindex(columns=columns)
    existing = read_results(path).reindex(columns=columns)  # older layouts: NaN keys
    done = _done_keys(existing)
    if done:
        # compared as read_results would read them back (label_fraction 1.0 -> "1")
        as_read = rows.assign(label_fraction=[fmt_fraction(v) for v in rows["label_fraction"]])
        rows = rows[[key not in done for key in _keys(as_read)]]
    if rows.empty:
        return 0
    n_new = len(rows)
    new = not path.is_file() or path.stat().st_size == 0
    if not new and pd.read_csv(path, nrows=0).columns.tolist() != columns:
        # a file of an older layout: rewrite it whole in the current columns
        _replace_text(path, pd.concat([existing, rows]).to_csv(index=False))
    else:
        data = rows.to_csv(index=False, header=new).encode()
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            written = os.write(fd, data)
            while written < len(data):  # a regular file takes it at once; just in case
                written += os.write(fd, data[written:])
        finally:
            os.close(fd)
    _replace_text(path.with_suffix(".json"), read_results(path).to_json(orient="records", indent=1))
    return n_new


def _replace_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)  # atomic on one file system
    finally:
        tmp.unlink(missing_ok=True)


class FolderLockedError(RuntimeError):
    """Another invocation holds an output folder's lock."""


@contextmanager
def folder_lock(folder: Path) -> Iterator[Path]:
    """Hold the output folder's lock file for the life of the block.

    Parameters
    ----------
    folder : path-like
        The output folder (created).

    Yields
    ------
    Path
        The lock file.

    Raises
    ------
    FolderLockedError
        If another process (or another block) holds it; the message names it.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_FILE
    fh = open(path, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        holder = fh.read().strip() or "another process"
        fh.close()
        raise FolderLockedError(
            f"{folder} is in use by another skeegvid benchmark ({holder}): only one invocation "
            "writes a folder at a time. Wait for it to end, or give another --out; use "
            "--n-jobs to run more fits at once."
        ) from None
    try:
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {platform.node()} since {datetime.now():%Y-%m-%d %H:%M}")
        fh.flush()
        yield path
    finally:
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()


def versions_text(versions: dict) -> str:
    """``{"torch": "2.9.1", ...}`` -> ``"torch=2.9.1;..."`` (the ``versions`` column).

    Parameters
    ----------
    versions : dict
        From :func:`skeegvid._provenance.package_versions`.

    Returns
    -------
    str
    """
    return ";".join(f"{name}={version}" for name, version in versions.items())


def _log_invocation(path: Path, fields: dict) -> None:
    """Append one JSON line: the time, ``sys.argv``, ``fields``, versions, threads, machine."""
    prov = provenance()
    record = {
        "time": datetime.now(UTC).isoformat(timespec="seconds"),
        "argv": sys.argv,
        **fields,
        "versions": prov["versions"],
        "threads": prov["threads"],
        "machine": prov["machine"],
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
