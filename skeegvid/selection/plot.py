"""Figure of one candidate-constrained selection (method §8).

Built on :class:`matplotlib.figure.Figure` directly (no pyplot), so it works
with the Agg backend, in scripts and on headless machines.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .grid import _check_grid_shape, cell_index_map
from .segmenters import check_image

__all__ = ["plot_selection"]


def plot_selection(
    image,
    posterior,
    candidate_cells: Sequence[int],
    chosen: int,
    grid_shape: tuple[int, int] = (6, 8),
    true: int | None = None,
    ax=None,
    masks=None,
    alpha: float = 0.45,
    cmap: str = "magma",
    show_top: bool = True,
    legend: bool = True,
):
    """Show a scene, the decoded posterior over the grid and the selection.

    Parameters
    ----------
    image : ndarray of shape (H, W, 3)
        The camera image (uint8, or float in ``[0, 1]``).
    posterior : array-like of shape (N * M,)
        Decoder output per cell (probabilities or scores; NaN = no score),
        drawn as a semi-transparent heatmap over the image.
    candidate_cells : sequence of int
        Cell of each candidate object; the cells are outlined and numbered
        with the candidate index ``j``.
    chosen : int
        Index ``j`` of the chosen candidate (highlighted in green).
    grid_shape : (int, int), default=(6, 8)
        ``(N, M)``; cell ``i`` is row ``i // M``, column ``i % M``.
    true : int, optional
        Index of the true target; outlined in red (dashed, over the chosen
        box when they coincide) and stated in the title.
    ax : matplotlib Axes, optional
        Axes to draw into; a new Figure is made when omitted.
    masks : ndarray of shape (J, H, W), optional
        Candidate masks; the chosen object's outline is drawn when given.
    alpha : float, default=0.45
        Opacity of the heatmap.
    cmap : str, default="magma"
        Colormap of the heatmap.
    show_top : bool, default=True
        Mark the decoder's top cell over the whole grid (the argmax of
        ``posterior``, before the candidates constrain it) with a star.
    legend : bool, default=True
        Add a legend below the image naming the boxes and the star.

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    rgb = check_image(image)
    height, width = rgb.shape[:2]
    n_rows, n_cols = _check_grid_shape(grid_shape)
    posterior = np.asarray(posterior, dtype=np.float64).ravel()
    if posterior.size != n_rows * n_cols:
        raise ValueError(
            f"posterior has {posterior.size} values but the {n_rows}x{n_cols} grid has "
            f"{n_rows * n_cols} cells."
        )
    cells = np.asarray(candidate_cells, dtype=np.int64).ravel()
    if cells.size == 0:
        raise ValueError("candidate_cells is empty.")
    if np.any((cells < 0) | (cells >= n_rows * n_cols)):
        raise ValueError(f"candidate_cells {cells.tolist()} are outside the grid.")
    for name, value in (("chosen", chosen), ("true", true)):
        if value is not None and not 0 <= int(value) < len(cells):
            raise ValueError(f"{name}={value} is not a candidate index (0..{len(cells) - 1}).")

    if ax is None:
        # The colorbar takes about 15 % of the width; the title and legend about 1.2 in.
        fig = Figure(figsize=(7.0, 6.0 * height / width + 1.2), layout="constrained")
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    ax.imshow(rgb, extent=(0, width, height, 0), interpolation="nearest")
    heat = np.ma.masked_invalid(posterior.reshape(n_rows, n_cols))
    im = ax.imshow(
        heat, extent=(0, width, height, 0), cmap=cmap, alpha=alpha, interpolation="nearest"
    )
    fig.colorbar(im, ax=ax, fraction=0.035, pad=0.02, label="decoder output per cell")

    # Cell edges follow the exact pixel split of masks_to_cells.
    cmap_idx = cell_index_map((height, width), (n_rows, n_cols))
    row_edges = np.r_[np.flatnonzero(np.diff(cmap_idx[:, 0] // n_cols)) + 1, height]
    col_edges = np.r_[np.flatnonzero(np.diff(cmap_idx[0] % n_cols)) + 1, width]
    row_edges, col_edges = np.r_[0, row_edges], np.r_[0, col_edges]
    for r in row_edges[1:-1]:
        ax.axhline(r, color="white", lw=0.6, alpha=0.7)
    for c in col_edges[1:-1]:
        ax.axvline(c, color="white", lw=0.6, alpha=0.7)

    def cell_rect(cell, **kwargs):
        r, c = divmod(int(cell), n_cols)
        x0, y0 = col_edges[c], row_edges[r]
        return Rectangle(
            (x0, y0), col_edges[c + 1] - x0, row_edges[r + 1] - y0, fill=False, **kwargs
        )

    for j, cell in enumerate(cells):
        ax.add_patch(cell_rect(cell, edgecolor="cyan", lw=1.5, ls="--"))
        r, c = divmod(int(cell), n_cols)
        ax.text(
            col_edges[c] + 2,
            row_edges[r] + 2,
            str(j),
            color="cyan",
            fontsize=8,
            va="top",
            ha="left",
            fontweight="bold",
        )
    # Legend proxies: Rectangles at the origin, never added to the axes.
    handles = [
        Rectangle((0, 0), 1, 1, fill=False, edgecolor="cyan", lw=1.5, ls="--"),
        Rectangle((0, 0), 1, 1, fill=False, edgecolor="lime", lw=3.0),
    ]
    labels = ["candidate object j (its cell)", "chosen object (predicted)"]
    ax.add_patch(cell_rect(cells[int(chosen)], edgecolor="lime", lw=3.0))
    if true is not None:
        # Drawn over the chosen box, so a correct choice shows both colours.
        ax.add_patch(cell_rect(cells[int(true)], edgecolor="red", lw=2.5, ls="--"))
        handles.append(Rectangle((0, 0), 1, 1, fill=False, edgecolor="red", lw=2.5, ls="--"))
        labels.append("true object")
    finite = np.isfinite(posterior)
    if show_top and finite.any():
        top = int(np.flatnonzero(finite)[np.argmax(posterior[finite])])
        r, c = divmod(top, n_cols)
        (star,) = ax.plot(
            (col_edges[c] + col_edges[c + 1]) / 2,
            (row_edges[r] + row_edges[r + 1]) / 2,
            marker="*",
            color="white",
            mec="black",
            mew=0.8,
            ms=15,
            ls="none",
        )
        handles.append(star)
        labels.append("decoder's top cell (all cells)")
    if masks is not None:
        masks = np.asarray(masks)
        if masks.ndim != 3 or masks.shape[1:] != (height, width) or len(masks) != len(cells):
            raise ValueError(
                f"masks must be ({len(cells)}, {height}, {width}) to match the candidates and "
                f"the image, got {masks.shape}."
            )
        # Pixel centres sit at +0.5 in the image's extent.
        ax.contour(
            np.arange(width) + 0.5,
            np.arange(height) + 0.5,
            masks[int(chosen)].astype(float),
            levels=[0.5],
            colors="lime",
            linewidths=2.0,
        )

    title = f"chosen: object {int(chosen)} (cell {int(cells[int(chosen)])})"
    if true is not None:
        verdict = "correct" if cells[int(true)] == cells[int(chosen)] else "wrong"
        title += f" | true: object {int(true)} — {verdict}"
    ax.set_title(title, fontsize=10)
    if legend:
        ax.legend(
            handles,
            labels,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.01),
            ncol=2,
            fontsize=8,
            frameon=False,
            handlelength=1.6,
        )
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.set_xticks([])
    ax.set_yticks([])
    return fig
