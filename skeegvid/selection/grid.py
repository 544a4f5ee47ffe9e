"""Pixels to grid cells: the map shared by the decoder's labels and the scene images (method §8).

A scene image of ``H x W`` pixels is divided into the decoder's ``(N, M)``
grid, cells numbered row-major (cell ``i`` is row ``i // M``, column
``i % M``). :func:`cell_index_map` gives the cell of every pixel and
:func:`masks_to_cells` assigns each object mask to the cell that holds most
of its pixels.
"""

from __future__ import annotations

import numpy as np

from ..validation import check_grid_shape as _check_grid_shape

__all__ = ["cell_index_map", "masks_to_cells"]


def cell_index_map(image_shape: tuple[int, int], grid_shape=(6, 8)) -> np.ndarray:
    """Grid cell of every pixel of an ``(H, W)`` image.

    Pixel ``(r, c)`` belongs to row ``floor(r * N / H)`` and column
    ``floor(c * M / W)`` of the ``(N, M)`` grid, i.e. to cell
    ``row * M + col``. When ``H`` (``W``) is not a multiple of ``N`` (``M``),
    rows (columns) of cells therefore differ by at most one pixel in height
    (width); the split is exact and covers every pixel once.

    Parameters
    ----------
    image_shape : (int, int)
        ``(H, W)``.
    grid_shape : (int, int), default=(6, 8)
        ``(N, M)``.

    Returns
    -------
    cells : ndarray of shape (H, W), int64
    """
    n_rows, n_cols = _check_grid_shape(grid_shape)
    height, width = (int(v) for v in image_shape)
    if height < 1 or width < 1:
        raise ValueError(f"image_shape must be positive, got {image_shape!r}.")
    row_of = (np.arange(height, dtype=np.int64) * n_rows) // height
    col_of = (np.arange(width, dtype=np.int64) * n_cols) // width
    return row_of[:, None] * n_cols + col_of[None, :]


def masks_to_cells(masks, grid_shape=(6, 8), image_shape: tuple[int, int] | None = None):
    """Assign each object mask to the grid cell holding most of its pixels (method §8).

    Parameters
    ----------
    masks : array-like of shape (n_objects, H, W)
        One mask per object; non-zero (``True``) pixels belong to the object.
    grid_shape : (int, int), default=(6, 8)
        ``(N, M)`` grid; cells are numbered row-major, cell ``i`` is row
        ``i // M``, column ``i % M``. Pixel ``(r, c)`` is in row
        ``floor(r * N / H)`` and column ``floor(c * M / W)`` (see
        :func:`cell_index_map`), which handles image sizes that are not
        multiples of the grid.
    image_shape : (int, int), optional
        If given, the masks must have this ``(H, W)`` (e.g. the image's).

    Returns
    -------
    cells : ndarray of shape (n_objects,), int64
        A mask split evenly between several cells goes to the lowest cell
        index among them (deterministic tie-break).

    Raises
    ------
    ValueError
        If ``masks`` is not 3-D, does not match ``image_shape``, or a mask is
        empty (the message names the object index).

    Examples
    --------
    >>> masks = np.zeros((1, 6, 8), dtype=bool)
    >>> masks[0, 2, 3:5] = True  # two pixels in cell 19, none elsewhere
    >>> masks_to_cells(masks).tolist()
    [19]
    """
    masks = np.asarray(masks)
    if masks.ndim != 3:
        hint = " Wrap a single mask as masks[None]." if masks.ndim == 2 else ""
        raise ValueError(
            f"masks must be a stack of shape (n_objects, H, W), got an array of shape "
            f"{masks.shape}.{hint}"
        )
    n_rows, n_cols = _check_grid_shape(grid_shape)
    n_objects, height, width = masks.shape
    if image_shape is not None and (height, width) != tuple(int(v) for v in image_shape[:2]):
        raise ValueError(
            f"The masks are {height}x{width} pixels but the image is "
            f"{image_shape[0]}x{image_shape[1]}: masks must have the image's size."
        )
    masks = masks != 0
    cell_map = cell_index_map((height, width), (n_rows, n_cols)).ravel()
    cells = np.empty(n_objects, dtype=np.int64)
    for j in range(n_objects):
        counts = np.bincount(cell_map[masks[j].ravel()], minlength=n_rows * n_cols)
        if counts.sum() == 0:
            raise ValueError(f"Mask of object {j} is empty: it cannot be assigned to a cell.")
        cells[j] = int(np.argmax(counts))  # first maximum = lowest cell index
    return cells


def _is_int_like(values: np.ndarray) -> bool:
    """Whether ``values`` hold whole numbers (integers, or finite integral floats; not bool)."""
    return values.dtype != bool and (
        np.issubdtype(values.dtype, np.integer)
        or (
            np.issubdtype(values.dtype, np.floating)
            and np.all(np.isfinite(values))
            and np.all(values == np.round(values))
        )
    )
