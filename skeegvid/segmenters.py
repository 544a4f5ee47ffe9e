"""Object segmenters: moved to :mod:`skeegvid.selection.segmenters`.

Deprecated: ``skeegvid.segmenters`` still gives its old names, each with a
DeprecationWarning naming its new home (see :mod:`skeegvid._compat`).
"""

from __future__ import annotations

from ._compat import moved_names

_HOMES = {
    "ClassicalSegmenter": "skeegvid.selection.segmenters",
    "SAMSegmenter": "skeegvid.selection.segmenters",
    "Segmenter": "skeegvid.selection.segmenters",
    "check_image": "skeegvid.selection.segmenters",
}
__all__ = sorted(_HOMES)
__getattr__ = moved_names(__name__, _HOMES)


def __dir__():
    return __all__
