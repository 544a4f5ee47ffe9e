"""Tests of the object segmenters, :mod:`skeegvid.selection.segmenters` (SPEC §8)."""

from __future__ import annotations

import numpy as np
import pytest

from skeegvid.datasets.scenes import simulate_scene
from skeegvid.selection import ClassicalSegmenter, SAMSegmenter, masks_to_cells


@pytest.mark.parametrize("seed", range(5))
def test_classical_segmenter_finds_simulated_objects(seed):
    n_objects = 2 + seed % 4
    scene = simulate_scene(n_objects=n_objects, random_state=seed)
    masks = ClassicalSegmenter().segment(scene.image)
    assert masks.dtype == bool and masks.shape == (n_objects, 240, 320)
    assert sorted(masks_to_cells(masks).tolist()) == sorted(scene.cells.tolist())
    # Each found mask overlaps one true mask closely.
    for mask in masks:
        iou = (mask & scene.masks).sum((1, 2)) / (mask | scene.masks).sum((1, 2))
        assert iou.max() > 0.85


def test_classical_segmenter_empty_table_and_float_image():
    scene = simulate_scene(n_objects=1, random_state=3)
    table = scene.image.copy()
    table[scene.masks[0]] = np.median(scene.image.reshape(-1, 3), axis=0).astype(np.uint8)
    assert ClassicalSegmenter().segment(table).shape[0] == 0
    masks = ClassicalSegmenter().segment(scene.image / 255.0)
    assert masks_to_cells(masks).tolist() == scene.cells.tolist()
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        ClassicalSegmenter().segment(scene.image[..., 0])


def test_sam_segmenter_missing_checkpoint_reports_the_file(tmp_path):
    missing = tmp_path / "no_such_sam.pth"
    with pytest.raises(FileNotFoundError, match="no_such_sam.pth"):
        SAMSegmenter(missing)


def test_sam_segmenter_without_package_says_how_to_install(tmp_path):
    try:
        import segment_anything  # noqa: F401
    except ImportError:
        checkpoint = tmp_path / "sam.pth"
        checkpoint.write_bytes(b"not a real checkpoint")
        with pytest.raises(ImportError, match="pip install segment-anything"):
            SAMSegmenter(checkpoint)
    else:
        pytest.skip("segment-anything is installed")


def test_sam_segmenter_random_weights_when_package_installed():
    pytest.importorskip("segment_anything")
    seg = SAMSegmenter(None, points_per_side=4)
    image = simulate_scene(n_objects=2, image_size=(64, 64), grid_shape=(2, 2), random_state=0)
    with pytest.warns(UserWarning, match="randomly initialised"):
        masks = seg.segment(image.image)
    assert masks.ndim == 3 and masks.shape[1:] == (64, 64) and masks.dtype == bool
