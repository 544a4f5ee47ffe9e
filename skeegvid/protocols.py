"""The study's evaluation protocols: moved to :mod:`skeegvid.evaluation`.

Deprecated: ``skeegvid.protocols`` still gives its old names, each with a
DeprecationWarning naming its new home (see :mod:`skeegvid._compat`).
"""

from __future__ import annotations

from ._compat import moved_names

_HOMES = {
    "load_dataset": "skeegvid.evaluation.data",
    "split_sessions": "skeegvid.evaluation.data",
    "DEFAULT_SEEDS": "skeegvid.evaluation.protocols",
    "RESULT_COLUMNS": "skeegvid.evaluation.protocols",
    "leave_one_subject_out": "skeegvid.evaluation.protocols",
    "pooled_cross_session": "skeegvid.evaluation.protocols",
    "within_subject": "skeegvid.evaluation.protocols",
}
__all__ = sorted(_HOMES)
__getattr__ = moved_names(__name__, _HOMES)


def __dir__():
    return __all__
