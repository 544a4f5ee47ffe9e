"""Tests of the pixel-to-cell map, :mod:`skeegvid.selection.grid` (SPEC §8)."""

from __future__ import annotations

import numpy as np
import pytest

from skeegvid.datasets.scenes import simulate_scene
from skeegvid.selection import cell_index_map, masks_to_cells


def test_masks_to_cells_straddling_object_majority_wins():
    # 60x80 image on a 6x8 grid: 10x10-pixel cells.
    masks = np.zeros((2, 60, 80), dtype=bool)
    masks[0, 12:18, 6:14] = True  # cols 6-9 in cell 8 (24 px), cols 10-13 in cell 9 (24 px) ...
    masks[0, 12:18, 14:16] = True  # ... plus 12 more in cell 9: cell 9 wins
    masks[1, 55:60, 75:80] = True  # last cell
    masks[1, 45:47, 70:72] = True  # 4 px in cell 39, minority
    assert masks_to_cells(masks).tolist() == [9, 47]


def test_masks_to_cells_tie_is_lowest_cell():
    masks = np.zeros((2, 60, 80), dtype=bool)
    masks[0, 8:12, 8:12] = True  # 4 px in each of cells 0, 1, 8, 9
    masks[1, 25:35, 55:65] = True  # 25 px in each of cells 21, 22, 29, 30
    assert masks_to_cells(masks).tolist() == [0, 21]
    # Permuting nothing else, the answer does not depend on object order.
    assert masks_to_cells(masks[::-1]).tolist() == [21, 0]


def test_masks_to_cells_non_divisible_image():
    # 7x10 image on a 6x8 grid: pixel (r, c) -> row floor(6r/7), col floor(8c/10).
    cmap = cell_index_map((7, 10), (6, 8))
    rows = (np.arange(7) * 6) // 7
    cols = (np.arange(10) * 8) // 10
    expected = rows[:, None] * 8 + cols[None, :]
    np.testing.assert_array_equal(cmap, expected)
    assert set(np.unique(cmap)) == set(range(48))  # every cell gets pixels
    # One pixel per mask: each maps to its own pixel's cell.
    masks = np.zeros((70, 7, 10), dtype=bool)
    masks[np.arange(70), np.arange(70) // 10, np.arange(70) % 10] = True
    np.testing.assert_array_equal(masks_to_cells(masks), expected.ravel())
    # Bottom-right pixel is the last cell; pixel (6, 0) is row 5.
    assert cmap[6, 9] == 47 and cmap[6, 0] == 40 and cmap[1, 1] == 0


def test_masks_to_cells_errors():
    masks = np.zeros((3, 12, 16), dtype=bool)
    masks[0, 0, 0] = masks[2, 5, 5] = True
    with pytest.raises(ValueError, match="object 1 is empty"):
        masks_to_cells(masks)
    with pytest.raises(ValueError, match=r"\(n_objects, H, W\)"):
        masks_to_cells(masks[0])
    with pytest.raises(ValueError, match="image is 24x16"):
        masks_to_cells(masks[[0]], image_shape=(24, 16))
    with pytest.raises(ValueError, match="grid_shape"):
        masks_to_cells(masks[[0]], grid_shape=(6,))


# ---------------------------------------------------------------- scenes
def test_simulate_scene_contract():
    scene = simulate_scene(n_objects=5, grid_shape=(6, 8), image_size=(120, 200), random_state=2)
    assert scene.image.shape == (120, 200, 3) and scene.image.dtype == np.uint8
    assert scene.masks.shape == (5, 120, 200) and scene.masks.dtype == bool
    assert len(np.unique(scene.cells)) == 5
    np.testing.assert_array_equal(masks_to_cells(scene.masks), scene.cells)
    assert scene.masks.sum(0).max() == 1  # disjoint
    same = simulate_scene(n_objects=5, grid_shape=(6, 8), image_size=(120, 200), random_state=2)
    np.testing.assert_array_equal(same.image, scene.image)
    forced = simulate_scene(cells=[47, 0], random_state=0)
    assert forced.cells.tolist() == [47, 0]
    with pytest.raises(ValueError, match="distinct"):
        simulate_scene(cells=[3, 3])
