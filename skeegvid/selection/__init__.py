"""Candidate-constrained target selection (method §8).

A scene image is divided into the decoder's ``(N, M)`` grid; each segmented
object is assigned to the cell that holds most of its mask's pixels
(:func:`masks_to_cells`). With candidate cells ``g(o_1) .. g(o_J)`` and EEG
scores ``l`` over all ``N * M`` cells, the chosen object is
``argmax_j l[g(o_j)]`` (:class:`CandidateSelector`). The segmenter only
proposes candidates; the EEG decides. Chance is ``1 / J``.

The package follows the data, image to decision:

* :mod:`~skeegvid.selection.segmenters`: image -> object masks
  (:class:`ClassicalSegmenter`, :class:`SAMSegmenter`);
* :mod:`~skeegvid.selection.grid`: masks -> grid cells
  (:func:`cell_index_map`, :func:`masks_to_cells`);
* :mod:`~skeegvid.selection.candidates`: any form of candidates -> the
  cells of each trial;
* :mod:`~skeegvid.selection.selector`: EEG scores at those cells -> the chosen
  object (:class:`CandidateSelector`);
* :mod:`~skeegvid.selection.plot`: the figure of one selection
  (``plot_selection``, on :class:`matplotlib.figure.Figure`; it never switches
  the matplotlib backend).

Importing it loads neither torch, matplotlib nor the estimators: the default
decoder (``skeegvid.EEGVIDClassifier``) is imported when a selector without a
decoder is fitted.
"""

from __future__ import annotations

from .grid import _check_grid_shape, cell_index_map, masks_to_cells  # noqa: F401
from .segmenters import ClassicalSegmenter, SAMSegmenter, Segmenter, check_image  # noqa: F401
from .selector import CandidateSelector

__all__ = [
    "CandidateSelector",
    "ClassicalSegmenter",
    "SAMSegmenter",
    "Segmenter",
    "cell_index_map",
    "masks_to_cells",
]
