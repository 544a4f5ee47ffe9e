"""Candidate sets to grid cells: what :class:`~skeegvid.selection.CandidateSelector` reads.

A trial's candidates come as a list of cell indices, a boolean mask stack
``(J, H, W)`` or an RGB image ``(H, W, 3)`` to segment; :func:`resolve_candidates`
turns any of them (per trial, or one set for all trials) into the candidate
cells of each trial and checks them against the grid and the decoder's classes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .grid import _check_grid_shape, _is_int_like, masks_to_cells
from .segmenters import check_image

__all__ = ["entry_to_cells", "resolve_candidates"]


def resolve_candidates(
    candidates,
    n_trials: int | None,
    grid_shape,
    segmenter=None,
    cell_columns: np.ndarray | None = None,
) -> list[np.ndarray]:
    """Candidate cells per trial, validated against the grid.

    Parameters
    ----------
    candidates
        Per trial, a list of cells, a mask stack ``(J, H, W)`` or an image
        ``(H, W, 3)``; or a single such set, broadcast to every trial. See
        the Notes of :class:`~skeegvid.selection.CandidateSelector`.
    n_trials : int or None
        Number of trials of ``X``; ``None`` skips the count check and the
        broadcast.
    grid_shape : (int, int)
        ``(N, M)``.
    segmenter : object with ``segment(image) -> masks``, or callable, optional
        Reads images; without it a 3-D array is a mask stack.
    cell_columns : ndarray of shape (N * M,), optional
        The decoder's column of each cell, ``-1`` where it has no class; when
        given, candidates in such cells are refused.

    Returns
    -------
    cells : list of ndarray of int64
        ``cells[i]`` holds the candidate cells of trial ``i``.
    """
    n_rows, n_cols = _check_grid_shape(grid_shape)
    if candidates is None:
        raise ValueError("candidates is required.")
    if isinstance(candidates, np.ndarray):
        if candidates.ndim <= 1 or (candidates.ndim == 3):
            per_trial, single = [candidates], True
        elif candidates.ndim in (2, 4):
            per_trial, single = list(candidates), False
        else:
            raise ValueError(
                f"candidates as an array must be 1-D to 4-D, got shape {candidates.shape}."
            )
    elif isinstance(candidates, Sequence) and not isinstance(candidates, str):
        if len(candidates) > 0 and all(np.ndim(c) == 0 for c in candidates):
            per_trial, single = [candidates], True
        else:
            per_trial, single = list(candidates), False
    else:
        raise TypeError(
            "candidates must be a list (one entry per trial) of cell lists, mask stacks "
            f"or images, or one such set for all trials; got {type(candidates).__name__}."
        )
    if not single and n_trials is not None and len(per_trial) != n_trials:
        raise ValueError(
            f"candidates has {len(per_trial)} entries but X has {n_trials} trials: give "
            "one candidate set per trial (or a single set for all trials)."
        )
    cells = [
        entry_to_cells(entry, i, (n_rows, n_cols), segmenter, cell_columns)
        for i, entry in enumerate(per_trial)
    ]
    if single and n_trials is not None:
        cells = cells * n_trials
    return cells


def entry_to_cells(
    entry,
    i: int,
    grid_shape: tuple[int, int],
    segmenter=None,
    cell_columns: np.ndarray | None = None,
) -> np.ndarray:
    """Candidate cells of one trial's entry (cells, mask stack or image).

    Parameters
    ----------
    entry : array-like
        Cells ``(J,)``, masks ``(J, H, W)``, or an image ``(H, W, 3)`` when
        ``segmenter`` is set.
    i : int
        Trial index, named in the error messages.
    grid_shape : (int, int)
        ``(N, M)``, already checked.
    segmenter, cell_columns
        See :func:`resolve_candidates`.

    Returns
    -------
    cells : ndarray of shape (J,), int64
    """
    n_cells = grid_shape[0] * grid_shape[1]
    arr = np.asarray(entry)
    if arr.ndim == 3:
        is_image = segmenter is not None and arr.shape[-1] == 3 and arr.dtype != bool
        if is_image:
            image = check_image(arr)
            masks = segmenter.segment(arr) if hasattr(segmenter, "segment") else segmenter(arr)
            masks = np.asarray(masks)
            if masks.ndim == 3 and masks.shape[0] == 0:
                raise ValueError(f"The segmenter found no object in the image of trial {i}.")
            try:
                cells = masks_to_cells(masks, grid_shape, image_shape=image.shape[:2])
            except ValueError as exc:
                raise ValueError(f"Segmenter output for trial {i}: {exc}") from None
        else:
            if arr.shape[0] == 0:
                raise ValueError(f"Trial {i} has an empty mask stack (no candidates).")
            try:
                cells = masks_to_cells(arr, grid_shape)
            except ValueError as exc:
                raise ValueError(f"Candidates of trial {i}: {exc}") from None
    elif arr.ndim <= 1:
        arr = arr.ravel()
        if arr.size == 0:
            raise ValueError(f"Trial {i} has no candidates.")
        if not _is_int_like(arr):
            raise ValueError(
                f"Candidate cells of trial {i} must be integers, got {arr.tolist()!r}."
            )
        cells = arr.astype(np.int64)
    else:
        raise ValueError(
            f"Candidates of trial {i} must be a list of cells, a mask stack (J, H, W) or "
            f"an image (H, W, 3) with a segmenter; got an array of shape {arr.shape}."
        )
    outside = cells[(cells < 0) | (cells >= n_cells)]
    if outside.size:
        raise ValueError(
            f"Candidate cells {outside.tolist()} of trial {i} are outside the "
            f"{grid_shape[0]}x{grid_shape[1]} grid (cells 0..{n_cells - 1})."
        )
    if cell_columns is not None:
        unknown = cells[cell_columns[cells] < 0]
        if unknown.size:
            raise ValueError(
                f"Candidate cells {unknown.tolist()} of trial {i} are not among the "
                "decoder's classes_; it cannot score them."
            )
    return cells
