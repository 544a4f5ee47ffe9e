"""Simulated tabletop scenes and target-selection sessions (method §8).

:func:`simulate_scene` draws a camera image of a plain table (a mild
lighting gradient and sensor noise) with a few coloured discs and
rectangles, each centred inside its own cell of the ``(N, M)`` grid, and
returns the true masks and cells. :func:`simulate_selection_session` pairs
each scene with an EEG trial of :func:`~skeegvid.datasets.simulated.simulate_vig48`
whose label is the cell of the target object, so the whole loop
(segment → map to cells → decode → select) can be run offline.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sklearn.utils import Bunch, check_random_state

from ..validation import check_grid_shape as _check_grid

__all__ = ["simulate_scene", "simulate_selection_session"]

# Saturated object colours (RGB in [0, 1]); the table is a low-saturation colour.
_PALETTE = np.array(
    [
        [0.85, 0.10, 0.10],  # red
        [0.10, 0.60, 0.15],  # green
        [0.10, 0.25, 0.85],  # blue
        [0.95, 0.80, 0.05],  # yellow
        [0.80, 0.10, 0.75],  # magenta
        [0.05, 0.70, 0.75],  # cyan
        [0.95, 0.45, 0.05],  # orange
        [0.40, 0.10, 0.60],  # purple
        [0.10, 0.10, 0.10],  # black
    ]
)
_TABLES = np.array(
    [
        [0.78, 0.72, 0.62],  # beige
        [0.60, 0.45, 0.32],  # light wood
        [0.70, 0.70, 0.70],  # light grey
        [0.88, 0.87, 0.84],  # off-white
    ]
)
_MIN_DELTA_E = 35.0  # object colours must stand out from the table this much


def simulate_scene(
    n_objects: int = 4,
    grid_shape: tuple[int, int] = (6, 8),
    image_size: tuple[int, int] = (240, 320),
    random_state=None,
    cells: Sequence[int] | None = None,
) -> Bunch:
    """Simulate an RGB tabletop image with coloured objects in distinct grid cells.

    Each object is a disc or a rectangle centred near the centre of its cell
    (jitter up to 8 % of the cell size) with a radius / half-side of at most
    0.38 cell sizes, so it lies inside its cell.

    Parameters
    ----------
    n_objects : int, default=4
        Number of objects ``J`` (at most ``N * M``).
    grid_shape : (int, int), default=(6, 8)
        ``(N, M)`` grid; cell ``i`` is row ``i // M``, column ``i % M``.
    image_size : (int, int), default=(240, 320)
        ``(H, W)`` in pixels; each cell must be at least 8 pixels a side.
    random_state : int, RandomState instance or None, default=None
        Seed.
    cells : sequence of int, optional
        The objects' cells, distinct (then ``n_objects`` is ``len(cells)``);
        drawn at random without replacement when omitted.

    Returns
    -------
    Bunch
        ``image`` (H, W, 3) uint8; ``masks`` (J, H, W) bool, the true object
        masks (disjoint); ``cells`` (J,) int; ``colors`` (J, 3) float RGB in
        ``[0, 1]``; ``shapes``, ``"disc"`` or ``"rect"`` per object;
        ``table_color`` (3,); ``grid_shape``.
    """
    from skimage.color import deltaE_cie76, rgb2lab

    rng = check_random_state(random_state)
    n_rows, n_cols = _check_grid(grid_shape)
    n_cells = n_rows * n_cols
    height, width = (int(v) for v in image_size)
    cell_h, cell_w = height / n_rows, width / n_cols
    if min(cell_h, cell_w) < 8:
        raise ValueError(
            f"image_size={image_size} is too small for a {n_rows}x{n_cols} grid: cells must be "
            "at least 8 pixels a side."
        )
    if cells is None:
        n_objects = int(n_objects)
        if not 1 <= n_objects <= min(n_cells, len(_PALETTE)):
            raise ValueError(
                f"n_objects must be in 1..{min(n_cells, len(_PALETTE))}, got {n_objects}."
            )
        cells = rng.choice(n_cells, size=n_objects, replace=False)
    cells = np.asarray(cells, dtype=np.int64).ravel()
    if len(cells) < 1 or len(cells) > len(_PALETTE):
        raise ValueError(f"Expected 1..{len(_PALETTE)} cells, got {len(cells)}.")
    if np.any((cells < 0) | (cells >= n_cells)) or len(np.unique(cells)) != len(cells):
        raise ValueError(f"cells must be distinct integers in 0..{n_cells - 1}, got {cells}.")

    # Table: a base colour, a linear lighting gradient (±6 %) and noise.
    table = _TABLES[rng.randint(len(_TABLES))] + rng.uniform(-0.03, 0.03, 3)
    rows, cols = np.mgrid[0:height, 0:width]
    gx, gy = rng.uniform(-0.06, 0.06, 2)
    light = 1.0 + gx * (cols / width - 0.5) * 2 + gy * (rows / height - 0.5) * 2
    image = table[None, None, :] * light[:, :, None]

    # Object colours: distinct palette entries far from the table colour.
    table_lab = rgb2lab(np.clip(table, 0, 1)[None, None, :])[0, 0]
    far = [
        i
        for i, c in enumerate(_PALETTE)
        if deltaE_cie76(rgb2lab(c[None, None, :])[0, 0], table_lab) > _MIN_DELTA_E
    ]
    if len(far) < len(cells):
        far = list(range(len(_PALETTE)))
    colors = _PALETTE[rng.choice(far, size=len(cells), replace=False)]
    colors = np.clip(colors + rng.uniform(-0.04, 0.04, colors.shape), 0, 1)

    masks = np.zeros((len(cells), height, width), dtype=bool)
    shapes = []
    for j, cell in enumerate(cells):
        r, c = divmod(int(cell), n_cols)
        cy = (r + 0.5 + rng.uniform(-0.08, 0.08)) * cell_h
        cx = (c + 0.5 + rng.uniform(-0.08, 0.08)) * cell_w
        if rng.rand() < 0.5:
            radius = rng.uniform(0.25, 0.38) * min(cell_h, cell_w)
            mask = (rows + 0.5 - cy) ** 2 + (cols + 0.5 - cx) ** 2 <= radius**2
            shapes.append("disc")
        else:
            half_h = rng.uniform(0.22, 0.38) * cell_h
            half_w = rng.uniform(0.22, 0.38) * cell_w
            mask = (np.abs(rows + 0.5 - cy) <= half_h) & (np.abs(cols + 0.5 - cx) <= half_w)
            shapes.append("rect")
        masks[j] = mask
        # Objects are lit by the same gradient as the table.
        image[mask] = colors[j][None, :] * light[mask][:, None]

    image = image + rng.normal(0.0, 0.012, image.shape)
    image = np.round(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)
    return Bunch(
        image=image,
        masks=masks,
        cells=cells,
        colors=colors,
        shapes=shapes,
        table_color=table,
        grid_shape=(n_rows, n_cols),
    )


def simulate_selection_session(
    n_trials: int = 48,
    n_objects: int = 4,
    grid_shape: tuple[int, int] = (6, 8),
    random_state=None,
    signal_strength: float = 1.0,
    n_train_trials: int = 0,
    image_size: tuple[int, int] = (240, 320),
    **sim_kwargs,
) -> Bunch:
    """Simulate a target-selection session: scenes, targets and matching EEG trials.

    One pool of ``n_train_trials + n_trials`` EEG trials is drawn with
    :func:`~skeegvid.datasets.simulated.simulate_vig48` (labels balanced over
    the cells); its trials are shuffled, the first ``n_train_trials`` become a
    calibration set and the others the selection trials. For each selection
    trial, the EEG label is the cell of the target object: a scene is drawn
    with ``n_objects`` objects in distinct cells, one of them in the EEG
    trial's cell at a random position ``target_object``.

    Parameters
    ----------
    n_trials : int, default=48
        Selection trials (scenes).
    n_objects : int, default=4
        Objects per scene (``J``; chance is ``1 / J``).
    grid_shape : (int, int), default=(6, 8)
        ``(N, M)`` grid shared by the EEG labels and the images.
    random_state : int, RandomState instance or None, default=None
        Seed of everything (scenes, targets and the EEG simulator).
    signal_strength : float, default=1.0
        Passed to ``simulate_vig48``.
    n_train_trials : int, default=0
        Extra labelled EEG trials (same simulated user) to fit a decoder on.
    image_size : (int, int), default=(240, 320)
        Scene image size ``(H, W)``.
    **sim_kwargs
        Other ``simulate_vig48`` arguments (``n_days``, ``sfreq``,
        ``cue_duration``, ``fixed_duration``, …). ``n_trials_per_day``
        defaults to the smallest multiple of ``N * M`` that covers the pool.

    Returns
    -------
    Bunch
        ``X``: the selection trials' EEG (a list of ``(4, n_times_i)`` arrays,
        or a 3-D array with ``fixed_duration``); ``y``: their cells (the
        target cells); ``scenes``: one :func:`simulate_scene` Bunch per trial;
        ``target_object`` (n_trials,): index of the target among each scene's
        objects; ``cells``: list of each scene's object cells; ``day``;
        ``X_train``, ``y_train``, ``day_train``: the calibration trials;
        ``sfreq``, ``ch_names``, ``grid_shape``.
    """
    from .simulated import simulate_vig48

    rng = check_random_state(random_state)
    n_rows, n_cols = _check_grid(grid_shape)
    n_cells = n_rows * n_cols
    n_trials, n_train_trials, n_objects = int(n_trials), int(n_train_trials), int(n_objects)
    if n_trials < 1 or n_train_trials < 0:
        raise ValueError(
            f"n_trials must be >= 1 and n_train_trials >= 0, got {n_trials}, {n_train_trials}."
        )
    if not 1 <= n_objects <= min(n_cells, len(_PALETTE)):
        raise ValueError(f"n_objects must be in 1..{min(n_cells, len(_PALETTE))}, got {n_objects}.")
    n_pool = n_trials + n_train_trials
    n_days = int(sim_kwargs.pop("n_days", 1))
    if "n_trials_per_day" not in sim_kwargs:
        per_day = -(-n_pool // n_days)
        sim_kwargs["n_trials_per_day"] = n_cells * -(-per_day // n_cells)
    sim = simulate_vig48(
        n_days=n_days,
        grid_shape=(n_rows, n_cols),
        signal_strength=signal_strength,
        random_state=rng.randint(np.iinfo(np.int32).max),
        **sim_kwargs,
    )
    if len(sim.y) < n_pool:
        raise ValueError(
            f"The EEG simulator gave {len(sim.y)} trials, fewer than the {n_pool} needed; "
            "raise n_trials_per_day or n_days."
        )
    order = rng.permutation(len(sim.y))
    train_idx, test_idx = order[:n_train_trials], order[n_train_trials:n_pool]

    def take(idx):
        if isinstance(sim.X, np.ndarray):
            return sim.X[idx]
        return [sim.X[i] for i in idx]

    scenes, targets, cells = [], np.empty(n_trials, dtype=np.int64), []
    for i, k in enumerate(test_idx):
        target_cell = int(sim.y[k])
        others = rng.choice(np.setdiff1d(np.arange(n_cells), [target_cell]), n_objects - 1, False)
        j = rng.randint(n_objects)
        scene_cells = np.insert(others, j, target_cell)
        scene = simulate_scene(
            grid_shape=(n_rows, n_cols), image_size=image_size, random_state=rng, cells=scene_cells
        )
        scenes.append(scene)
        targets[i] = j
        cells.append(scene.cells)
    return Bunch(
        X=take(test_idx),
        y=sim.y[test_idx],
        day=sim.day[test_idx],
        scenes=scenes,
        target_object=targets,
        cells=cells,
        X_train=take(train_idx),
        y_train=sim.y[train_idx],
        day_train=sim.day[train_idx],
        sfreq=sim.sfreq,
        ch_names=sim.ch_names,
        grid_shape=(n_rows, n_cols),
    )
