"""Old home of the object segmenters; the code lives in :mod:`skeegvid.selection.segmenters`.

Kept so that ``from skeegvid.segmenters import ClassicalSegmenter`` (and the
other names below) still works.
"""

from __future__ import annotations

from .selection.segmenters import ClassicalSegmenter, SAMSegmenter, Segmenter, check_image

__all__ = ["ClassicalSegmenter", "SAMSegmenter", "Segmenter", "check_image"]
