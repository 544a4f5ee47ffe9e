"""The study's evaluation protocols: moved to :mod:`skeegvid.evaluation`.

The code now lives in :mod:`skeegvid.evaluation.protocols` (the protocols)
and :mod:`skeegvid.evaluation.data` (:func:`load_dataset`,
:func:`split_sessions`); this module re-exports its public names so that old
imports keep working.
"""

from __future__ import annotations

from .evaluation.data import load_dataset, split_sessions
from .evaluation.protocols import (
    DEFAULT_SEEDS,
    RESULT_COLUMNS,
    leave_one_subject_out,
    pooled_cross_session,
    within_subject,
)

__all__ = [
    "DEFAULT_SEEDS",
    "RESULT_COLUMNS",
    "leave_one_subject_out",
    "load_dataset",
    "pooled_cross_session",
    "split_sessions",
    "within_subject",
]
