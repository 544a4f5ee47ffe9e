"""Object segmenters that propose candidate targets in a scene image (method §8).

A segmenter has one method, ``segment(image) -> masks``: an RGB image
``(H, W, 3)`` (uint8, or float in ``[0, 1]``) goes in, a boolean stack
``(n_objects, H, W)`` comes out, one mask per object. The segmenter only
proposes candidates; the EEG decides which one is the target.

* :class:`ClassicalSegmenter` needs no model weights: it models the table
  from the image border and keeps the connected regions whose colour stands
  out from it. Good enough for coloured objects on a plain table.
* :class:`SAMSegmenter` wraps Meta's ``segment-anything`` automatic mask
  generator (the segmenter of the study) for users who have a checkpoint
  file. It never downloads anything.
"""

from __future__ import annotations

import importlib.util
import os
import warnings
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["ClassicalSegmenter", "SAMSegmenter", "Segmenter", "check_image"]


@runtime_checkable
class Segmenter(Protocol):
    """What :class:`~skeegvid.selection.CandidateSelector` needs from a segmenter."""

    def segment(self, image: np.ndarray) -> np.ndarray:
        """Return a boolean mask stack ``(n_objects, H, W)`` for an RGB image ``(H, W, 3)``.

        Parameters
        ----------
        image : ndarray of shape (H, W, 3)
            An RGB image.

        Returns
        -------
        ndarray of shape (n_objects, H, W) of bool
        """
        ...


def check_image(image) -> np.ndarray:
    """Validate an RGB image and return it as float64 in ``[0, 1]``, shape ``(H, W, 3)``.

    uint8 images are divided by 255; float images are expected in ``[0, 1]``
    (a float image whose maximum exceeds 1 is taken to be on the 0..255 scale).
    An alpha channel (``(H, W, 4)``) is dropped.

    Raises
    ------
    ValueError
        If the image is not ``(H, W, 3)`` or ``(H, W, 4)``, or is empty.
    """
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[-1] not in (3, 4):
        raise ValueError(
            f"Expected an RGB image of shape (H, W, 3), got an array of shape {image.shape}."
        )
    if image.shape[0] < 1 or image.shape[1] < 1:
        raise ValueError(f"The image is empty (shape {image.shape}).")
    image = image[..., :3]
    if image.dtype == np.uint8:
        return image.astype(np.float64) / 255.0
    if not np.issubdtype(image.dtype, np.number) or image.dtype == bool:
        raise ValueError(f"Image dtype must be uint8 or float, got {image.dtype}.")
    image = image.astype(np.float64)
    if not np.all(np.isfinite(image)):
        raise ValueError("The image contains NaN or infinite values.")
    if image.max() > 1.0:
        image = image / 255.0
    return np.clip(image, 0.0, 1.0)


def _to_uint8(image) -> np.ndarray:
    return np.round(check_image(image) * 255.0).astype(np.uint8)


class ClassicalSegmenter:
    """Colour-contrast segmentation of objects on a plain table (no weights).

    1. The table colour is modelled in CIELAB space as a plane over the image
       (``colour = a + b * row + c * col``), fitted robustly on a band of
       ``border`` pixels around the image edge; a plane absorbs lighting
       gradients.
    2. Each pixel's colour difference (CIE76 ΔE) to the modelled table is
       thresholded at the table's own spread, ``median + noise_factor * σ``
       of the border pixels' ΔE (σ from the median absolute deviation), and
       never below ``min_contrast``. (Otsu's threshold was tried and rejected:
       with a few high-contrast objects it rises above the low-contrast
       ones, e.g. cyan on a grey table.)
    3. Morphological opening/closing and hole filling clean the foreground,
       connected components are labelled and regions smaller than
       ``min_area`` pixels are dropped.

    Objects whose colour is close to the table's, objects that touch each
    other (they merge into one region) and objects that cover most of the
    image border are outside what this method handles; use
    :class:`SAMSegmenter` for cluttered real scenes.

    Parameters
    ----------
    min_area : int, default=80
        Regions with fewer pixels are dropped (noise, specks).
    min_contrast : float, default=12.0
        Lowest ΔE (CIELAB units) that counts as foreground, whatever the
        table's noise; it keeps an object-free table from being split into noise.
    noise_factor : float, default=6.0
        Threshold in robust standard deviations of the table's ΔE above its median.
    border : int, default=4
        Width in pixels of the image-edge band used to model the table.
    opening_radius : int, default=1
        Radius of the disk used to open (remove thin noise) the foreground.
    closing_radius : int, default=2
        Radius of the disk used to close (bridge small gaps in) the foreground.
    max_objects : int, optional
        Keep at most this many regions, the largest first.

    Examples
    --------
    >>> from skeegvid.datasets.scenes import simulate_scene
    >>> scene = simulate_scene(n_objects=3, random_state=0)
    >>> ClassicalSegmenter().segment(scene.image).shape
    (3, 240, 320)
    """

    def __init__(
        self,
        min_area: int = 80,
        min_contrast: float = 12.0,
        noise_factor: float = 6.0,
        border: int = 4,
        opening_radius: int = 1,
        closing_radius: int = 2,
        max_objects: int | None = None,
    ):
        self.min_area = min_area
        self.min_contrast = min_contrast
        self.noise_factor = noise_factor
        self.border = border
        self.opening_radius = opening_radius
        self.closing_radius = closing_radius
        self.max_objects = max_objects

    def __repr__(self) -> str:
        return (
            f"ClassicalSegmenter(min_area={self.min_area}, min_contrast={self.min_contrast}, "
            f"noise_factor={self.noise_factor}, "
            f"border={self.border}, opening_radius={self.opening_radius}, "
            f"closing_radius={self.closing_radius}, max_objects={self.max_objects})"
        )

    def background_distance(self, image) -> np.ndarray:
        """Per-pixel colour difference ΔE ``(H, W)`` to the modelled table colour.

        Parameters
        ----------
        image : ndarray of shape (H, W, 3)
            An RGB image.

        Returns
        -------
        ndarray of shape (H, W)
        """
        from skimage.color import deltaE_cie76, rgb2lab

        rgb = check_image(image)
        height, width = rgb.shape[:2]
        border = int(self.border)
        if border < 1 or 2 * border >= min(height, width):
            raise ValueError(
                f"border={self.border} must be >= 1 and leave an interior in a "
                f"{height}x{width} image."
            )
        lab = rgb2lab(rgb)
        rows, cols = np.mgrid[0:height, 0:width]
        edge = np.zeros((height, width), dtype=bool)
        edge[:border] = edge[-border:] = True
        edge[:, :border] = edge[:, -border:] = True
        design = np.column_stack([np.ones(edge.sum()), rows[edge] / height, cols[edge] / width])
        target = lab[edge]
        # Robust plane fit: refit without the edge pixels far from the first
        # fit (an object touching the border must not tint the table model).
        keep = np.ones(len(target), dtype=bool)
        for _ in range(3):
            coef, *_ = np.linalg.lstsq(design[keep], target[keep], rcond=None)
            resid = np.linalg.norm(target - design @ coef, axis=1)
            scale = 1.4826 * np.median(np.abs(resid[keep] - np.median(resid[keep]))) + 1e-6
            new_keep = resid <= np.median(resid[keep]) + 3.0 * scale
            if new_keep.sum() < 3 or np.array_equal(new_keep, keep):
                break
            keep = new_keep
        full = np.stack([np.ones_like(rows, dtype=float), rows / height, cols / width], axis=-1)
        table = full @ coef
        return deltaE_cie76(lab, table)

    def segment(self, image) -> np.ndarray:
        """Segment the objects of an RGB image.

        Parameters
        ----------
        image : ndarray of shape (H, W, 3)
            uint8, or float in ``[0, 1]``.

        Returns
        -------
        masks : ndarray of shape (n_objects, H, W), bool
            One mask per region, in the order skimage's ``label`` numbers them
            (raster order of each region's first pixel), or the largest first
            when ``max_objects`` is set. ``n_objects`` may be 0.
        """
        from scipy.ndimage import binary_closing, binary_fill_holes, binary_opening
        from skimage.measure import label
        from skimage.morphology import disk

        distance = self.background_distance(image)
        height, width = distance.shape
        b = int(self.border)
        edge = np.concatenate(
            [distance[:b].ravel(), distance[-b:].ravel(), distance[b:-b, :b].ravel()]
            + [distance[b:-b, -b:].ravel()]
        )
        median = float(np.median(edge))
        sigma = 1.4826 * float(np.median(np.abs(edge - median)))
        threshold = max(median + float(self.noise_factor) * sigma, float(self.min_contrast))
        foreground = distance > threshold
        if self.opening_radius:
            foreground = binary_opening(foreground, structure=disk(int(self.opening_radius)))
        if self.closing_radius:
            # border_value=0 would erode objects at the image edge; pad instead.
            radius = int(self.closing_radius)
            padded = np.pad(foreground, radius, mode="edge")
            foreground = binary_closing(padded, structure=disk(radius))[
                radius:-radius, radius:-radius
            ]
        foreground = binary_fill_holes(foreground)
        labels = label(foreground, connectivity=2)
        n_labels = int(labels.max())
        if n_labels == 0:
            return np.zeros((0, height, width), dtype=bool)
        areas = np.bincount(labels.ravel(), minlength=n_labels + 1)[1:]
        kept = np.flatnonzero(areas >= int(self.min_area)) + 1
        if self.max_objects is not None:
            order = np.argsort(-areas[kept - 1], kind="stable")
            kept = kept[order[: int(self.max_objects)]]
        return labels[None, :, :] == kept[:, None, None]


class SAMSegmenter:
    """Segment Anything (SAM) automatic masks as candidate objects.

    Wraps ``segment_anything.SamAutomaticMaskGenerator`` (the segmenter of the
    EEG-VID study). It loads a checkpoint FILE you already have (e.g.
    ``sam_vit_b_01ec64.pth``) and never downloads anything. The file is
    checked first, then the package, both when the segmenter is built, so a
    wrong path is reported even where the package is not installed. The
    model is loaded on the first call to :meth:`segment`.

    SAM proposes masks for the table, for object parts and for objects; the
    masks larger than ``max_area_fraction`` of the image (table, wall) or
    smaller than ``min_area`` pixels are dropped and, with
    ``remove_overlaps=True``, so is any mask lying more than half inside a
    larger kept one (parts of an object). Masks are returned by decreasing
    ``predicted_iou``.

    Parameters
    ----------
    checkpoint : str or path-like or None
        Path to the SAM checkpoint. ``None`` builds the model with RANDOM
        weights (meaningless masks): for testing the plumbing only, and only
        where ``segment-anything`` is installed; a warning says so.
    model_type : {"vit_b", "vit_l", "vit_h"}, default="vit_b"
        Key of ``segment_anything.sam_model_registry``; must match the checkpoint.
    device : str, default="cpu"
        Torch device for the model.
    min_area : int, default=80
        Masks with fewer pixels are dropped.
    max_area_fraction : float, default=0.5
        Masks covering more than this fraction of the image are dropped.
    remove_overlaps : bool, default=True
        Drop masks lying mostly inside a larger kept mask.
    **generator_kwargs
        Passed to ``SamAutomaticMaskGenerator`` (e.g. ``points_per_side=16``,
        ``pred_iou_thresh=0.88``).

    Raises
    ------
    FileNotFoundError
        If ``checkpoint`` is not an existing file.
    ImportError
        If ``segment-anything`` is not installed.
    """

    def __init__(
        self,
        checkpoint,
        model_type: str = "vit_b",
        device: str = "cpu",
        min_area: int = 80,
        max_area_fraction: float = 0.5,
        remove_overlaps: bool = True,
        **generator_kwargs,
    ):
        self.checkpoint = checkpoint
        self.model_type = model_type
        self.device = device
        self.min_area = min_area
        self.max_area_fraction = max_area_fraction
        self.remove_overlaps = remove_overlaps
        self.generator_kwargs = generator_kwargs
        self._generator = None
        # Fail early, the file first (it does not need the package).
        if checkpoint is not None and not os.path.isfile(os.fspath(checkpoint)):
            raise FileNotFoundError(
                f"SAM checkpoint file not found: {os.fspath(checkpoint)!r}. Download a SAM "
                "checkpoint (e.g. sam_vit_b_01ec64.pth) yourself and pass its path; "
                "skeegvid never downloads model weights."
            )
        if importlib.util.find_spec("segment_anything") is None:
            raise ImportError(
                "SAMSegmenter needs the segment-anything package: pip install segment-anything "
                "(or use ClassicalSegmenter, which needs no model weights)."
            )

    def __repr__(self) -> str:
        return f"SAMSegmenter(checkpoint={self.checkpoint!r}, model_type={self.model_type!r})"

    def _get_generator(self):
        if self._generator is None:
            from segment_anything import SamAutomaticMaskGenerator, sam_model_registry

            if self.model_type not in sam_model_registry:
                raise ValueError(
                    f"Unknown SAM model_type {self.model_type!r}; expected one of "
                    f"{sorted(sam_model_registry)}."
                )
            if self.checkpoint is None:
                warnings.warn(
                    "SAMSegmenter(checkpoint=None) uses randomly initialised weights: the "
                    "masks are meaningless (testing only).",
                    UserWarning,
                    stacklevel=3,
                )
                checkpoint = None
            else:
                checkpoint = os.fspath(self.checkpoint)
            model = sam_model_registry[self.model_type](checkpoint=checkpoint)
            model.to(self.device)
            self._generator = SamAutomaticMaskGenerator(model, **self.generator_kwargs)
        return self._generator

    def segment(self, image) -> np.ndarray:
        """Segment an RGB image; returns a boolean stack ``(n_objects, H, W)``.

        Parameters
        ----------
        image : ndarray of shape (H, W, 3)
            An RGB image.

        Returns
        -------
        ndarray of shape (n_objects, H, W) of bool
        """
        rgb = _to_uint8(image)
        height, width = rgb.shape[:2]
        records = self._get_generator().generate(rgb)
        records = sorted(records, key=lambda r: -float(r.get("predicted_iou", 0.0)))
        max_area = float(self.max_area_fraction) * height * width
        kept: list[np.ndarray] = []
        for rec in records:
            mask = np.asarray(rec["segmentation"], dtype=bool)
            area = int(mask.sum())
            if area < int(self.min_area) or area > max_area:
                continue
            if self.remove_overlaps and any(
                (mask & k).sum() > 0.5 * area and k.sum() >= area for k in kept
            ):
                continue
            kept.append(mask)
        if not kept:
            return np.zeros((0, height, width), dtype=bool)
        return np.stack(kept)
