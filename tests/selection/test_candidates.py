"""Tests of candidate parsing, :mod:`skeegvid.selection.candidates` (SPEC §8)."""

from __future__ import annotations

import numpy as np
import pytest

from skeegvid.selection.candidates import resolve_candidates


def test_single_set_is_broadcast_and_per_trial_sets_are_kept():
    cells = resolve_candidates([4, 20, 33], 3, (6, 8))
    assert [c.tolist() for c in cells] == [[4, 20, 33]] * 3
    assert all(c.dtype == np.int64 for c in cells)
    cells = resolve_candidates([[1], [2, 3.0]], 2, (6, 8))
    assert [c.tolist() for c in cells] == [[1], [2, 3]]
    assert len(resolve_candidates([4, 20], None, (6, 8))) == 1


def test_mask_stacks_map_to_cells():
    masks = np.zeros((2, 6, 8), dtype=bool)
    masks[0, 0, 0] = masks[1, 5, 7] = True
    (cells,) = resolve_candidates(masks, None, (6, 8))
    assert cells.tolist() == [0, 47]


def test_cells_without_a_decoder_class_are_refused():
    columns = np.full(4, -1)
    columns[[0, 3]] = [0, 1]
    assert resolve_candidates([0, 3], 1, (2, 2), cell_columns=columns)[0].tolist() == [0, 3]
    with pytest.raises(ValueError, match=r"\[1\] of trial 0 are not among"):
        resolve_candidates([0, 1], 1, (2, 2), cell_columns=columns)
    with pytest.raises(ValueError, match="candidates is required"):
        resolve_candidates(None, 1, (2, 2))
    with pytest.raises(ValueError, match="grid_shape"):
        resolve_candidates(None, 1, (2,))
