""":class:`TrainingCheckpoint`: moved to :mod:`skeegvid.callbacks`.

Deprecated: ``skeegvid.checkpoint`` still gives its old names, each with a
DeprecationWarning naming its new home (see :mod:`skeegvid._compat`).
"""

from __future__ import annotations

from ._compat import moved_names

_HOMES = {
    "TrainingCheckpoint": "skeegvid.callbacks",
}
__all__ = sorted(_HOMES)
__getattr__ = moved_names(__name__, _HOMES)


def __dir__():
    return __all__
