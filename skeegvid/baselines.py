"""Classical anchors (TS+LR, CSP+LDA): moved to :mod:`skeegvid.evaluation.baselines`.

Deprecated: ``skeegvid.baselines`` still gives its old names, each with a
DeprecationWarning naming its new home (see :mod:`skeegvid._compat`).
"""

from __future__ import annotations

from ._compat import moved_names

_HOMES = {
    "WindowedClassifier": "skeegvid.evaluation.baselines",
    "make_csp_lda": "skeegvid.evaluation.baselines",
    "make_ts_lr": "skeegvid.evaluation.baselines",
}
__all__ = sorted(_HOMES)
__getattr__ = moved_names(__name__, _HOMES)


def __dir__():
    return __all__
