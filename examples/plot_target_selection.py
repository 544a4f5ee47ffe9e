"""Candidate-constrained target selection (SPEC §8): a weak 48-way decoder, a strong selector.

The assistive loop on simulated data, offline (no network, no model weights):

1. simulate one user's VIG-48 EEG (gaze on a 6 x 8 grid, signal strength 1.5,
   cues of 4 s from 2 recording days, shuffled): 192 calibration cues (4 per
   cell) and 96 selection cues, each selection cue with a tabletop scene of
   J = 4 objects, the target sitting in the cue's cell;
2. fit two EEG decoders on the calibration cues: EEG-VID
   (``EEGVIDClassifier``, both stages, a small encoder) and a classical
   reference (each channel's mean 1-s window shape + logistic regression);
3. segment each scene (``ClassicalSegmenter``), map every object to the grid
   cell holding most of its pixels, and let ``CandidateSelector`` pick the
   candidate whose cell the decoder scores highest;
4. print the accuracy against chance 1 / J: for the scenes (J = 4, trial and
   1-s window level), and for J = 2, 4, 8, 16 candidate cells drawn at random
   around the target, up to J = 48 (every cell a candidate: the unconstrained
   48-way argmax, i.e. the decoder's Top-1);
5. draw accuracy against J, and the first scene with its posterior and choice.

What it shows (measured at the default size, seed 0): EEG-VID's unconstrained
48-way argmax is right for 16.7 % of the cues (8 x chance 2.1 %), yet among
the 4 objects of a scene it picks the target in 57.3 % of the cues and 57.6 %
of the 1-s windows (chance 25 %); with random candidate cells the accuracy
falls from 81 % at J = 2 to 37 % at J = 16 (chance 50 % to 6 %). The
constraint turns a weak decoder into a usable selector: the fewer the
candidates, the higher the accuracy. The classical reference is barely above chance
over 48 cells (3.1 %) but still 51 % over 4 scene objects. 96 scenes: one
accuracy carries a sampling error of about 5 pts.

About 1.7 min on 2 CPU cores with 1 torch thread (EEG-VID training is most of
it). Sizes (flag ``--size`` or the environment variable
``SKEEGVID_EXAMPLE_SIZE``): ``tiny`` (smoke test, ~20 s, numbers
meaningless), ``default``, ``large`` (480 calibration cues, 10 per cell, and
192 selection cues, 60 + 100 epochs; not measured on CPU). The figure goes to
``--out`` (a folder, default: a new temporary folder).

    python examples/plot_target_selection.py [--size tiny|default|large] [--out FOLDER]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

SIZES = {
    "tiny": dict(n_train=192, n_select=16, stage1_epochs=1, stage2_epochs=1),
    "default": dict(n_train=192, n_select=96, stage1_epochs=10, stage2_epochs=25),
    "large": dict(n_train=480, n_select=192, stage1_epochs=60, stage2_epochs=100),
}
GRID = (6, 8)
SFREQ = 256.0
SIGNAL_STRENGTH = 1.5
N_OBJECTS = 4
J_VALUES = (2, 4, 8, 16, GRID[0] * GRID[1])


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--size",
        default=os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default"),
        help="tiny, default or large (default: $SKEEGVID_EXAMPLE_SIZE or 'default')",
    )
    parser.add_argument("--out", default=None, help="folder for the figure (default: a temp dir)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--device", default="cpu", help="torch device (default cpu)")
    args = parser.parse_args(argv)
    if args.size not in SIZES:
        parser.error(f"--size must be one of {sorted(SIZES)}, got {args.size!r}")
    return args


def window_shape(X, window_size=256, n_bins=16):
    """Per channel, the mean over a trial's 1-s windows of the window binned in time.

    The simulated gaze steps are locked to the 1-s windows, so the mean
    window shape carries the cell (the signs of the AF7/AF8 steps give the
    column and the row).
    """
    X = np.asarray(X)
    n_windows = X.shape[-1] // window_size
    X = X[..., : n_windows * window_size]
    X = X.reshape(len(X), X.shape[1], n_windows, n_bins, window_size // n_bins)
    return X.mean(axis=(2, 4)).reshape(len(X), -1)


def make_decoders(size, device):
    from sklearn.linear_model import LogisticRegression
    from sklearn.preprocessing import FunctionTransformer, StandardScaler

    from skeegvid import EEGVIDClassifier, TLPPretrainer, make_pipeline, make_preprocessing

    # The demo's small EEG-VID encoder (skeegvid demo), trained briefly.
    small = dict(
        sfreq=SFREQ,
        latent_dim=64,
        module_kwargs=dict(emb_dim=32, n_layers=1, pool=8),
        device=device,
        random_state=0,
        verbose=0,
    )
    stage1 = TLPPretrainer(
        "eegvid", lr=1e-3, max_epochs=size["stage1_epochs"], patience=None, **small
    )
    return {
        "window-shape+LR": make_pipeline(
            make_preprocessing(SFREQ),
            FunctionTransformer(window_shape, kw_args=dict(window_size=int(SFREQ))),
            StandardScaler(),
            LogisticRegression(C=0.1, max_iter=3000),
        ),
        "EEG-VID": make_pipeline(
            make_preprocessing(SFREQ),
            EEGVIDClassifier(
                "eegvid",
                pretrain=stage1,
                grid_shape=GRID,
                lr=3e-4,
                max_epochs=size["stage2_epochs"],
                patience=10,
                **small,
            ),
        ),
    }


def random_candidates(y, n_candidates, known, rng):
    """Per trial, ``n_candidates`` distinct ``known`` cells holding the target, shuffled."""
    cells, target = [], []
    for cell in y:
        others = rng.choice(np.setdiff1d(known, [cell]), n_candidates - 1, False)
        c = rng.permutation(np.r_[cell, others])
        cells.append(c)
        target.append(int(np.flatnonzero(c == cell)[0]))
    return cells, np.asarray(target)


def main(argv=None):
    args = parse_args(argv)
    size = SIZES[args.size]
    start = time.perf_counter()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="skeegvid-selection-"))
    out.mkdir(parents=True, exist_ok=True)
    import torch

    torch.set_num_threads(args.threads)
    from matplotlib.figure import Figure

    from skeegvid import CandidateSelector
    from skeegvid.datasets.scenes import simulate_selection_session
    from skeegvid.selection import ClassicalSegmenter, masks_to_cells
    from skeegvid.selection.plot import plot_selection

    n_cells = GRID[0] * GRID[1]
    session = simulate_selection_session(
        n_trials=size["n_select"],
        n_train_trials=size["n_train"],
        n_objects=N_OBJECTS,
        grid_shape=GRID,
        random_state=0,
        signal_strength=SIGNAL_STRENGTH,
        n_days=2,
        fixed_duration=4.0,
        sfreq=SFREQ,
    )
    # Segment every scene and map each object to a grid cell. The segmenter
    # numbers objects its own way, so the target's index is looked up by cell.
    segmenter = ClassicalSegmenter()
    masks = [segmenter.segment(scene.image) for scene in session.scenes]
    cells = [masks_to_cells(m, GRID) for m in masks]
    target = np.array(
        [int(np.flatnonzero(c == y)[0]) if y in c else -1 for c, y in zip(cells, session.y)]
    )
    # Keep the scenes where the segmenter found the target and every object sits in a
    # cell the decoders were calibrated on (they cannot score the others).
    known = np.unique(session.y_train)
    usable = np.flatnonzero(
        (target >= 0) & np.array([np.isin(c, known).all() for c in cells], dtype=bool)
    )
    X_sel, y_sel = session.X[usable], session.y[usable]
    scene_cells = [cells[i] for i in usable]
    print(
        f"VIG-48 simulator, {GRID[0]} x {GRID[1]} grid, strength {SIGNAL_STRENGTH}: "
        f"{len(session.y_train)} calibration cues, {len(session.y)} selection cues with "
        f"{N_OBJECTS}-object scenes; size {args.size!r}"
    )
    print(
        f"segmentation found the target in {np.sum(target >= 0)} of {len(target)} scenes; "
        f"{len(usable)} scenes scored ({len(known)} of {n_cells} cells calibrated)"
    )

    rng = np.random.default_rng(0)
    candidate_sets = {j: random_candidates(y_sel, j, known, rng) for j in J_VALUES[:-1]}
    # J = 48: every cell is a candidate, the selector's choice is the plain argmax.
    candidate_sets[n_cells] = (
        [known] * len(y_sel),
        np.searchsorted(known, y_sel),
    )

    rows, selectors = {}, {}
    for name, decoder in make_decoders(size, args.device).items():
        tic = time.perf_counter()
        selector = CandidateSelector(decoder, grid_shape=GRID).fit(session.X_train, session.y_train)
        selectors[name] = selector
        res = {j: selector.score(X_sel, t, c) for j, (c, t) in candidate_sets.items()}
        res["scene"] = selector.score(X_sel, target[usable], scene_cells)
        try:  # window level (SPEC §8's endpoint) needs the decoder's window methods
            res["scene windows"] = selector.score_windows(X_sel, target[usable], scene_cells)
        except AttributeError:
            res["scene windows"] = np.nan
        rows[name] = res
        print(f"fitted {name} in {time.perf_counter() - tic:.0f} s", flush=True)

    names = list(rows)
    print()
    header = f"{'candidates':<26}{'chance':>8}" + "".join(f"{n:>17}" for n in names)
    print(header)
    print("-" * len(header))

    def line(label, chance, key):
        cells_ = "".join(
            f"{'n/a':>17}" if np.isnan(rows[n][key]) else f"{rows[n][key]:>17.1%}" for n in names
        )
        print(f"{label:<26}{chance:>8.1%}{cells_}")

    line(f"scenes, J={N_OBJECTS} (trial)", 1 / N_OBJECTS, "scene")
    line(f"scenes, J={N_OBJECTS} (1-s window)", 1 / N_OBJECTS, "scene windows")
    for j in J_VALUES:
        label = f"random cells, J={j}" if j < n_cells else f"all {n_cells} cells (Top-1)"
        line(label, 1 / j, j)
    best = max(names, key=lambda n: rows[n]["scene"])
    print()
    print(
        f"Reading: with {best}, the unconstrained {n_cells}-way argmax is right for "
        f"{rows[best][n_cells]:.1%} of the cues ({rows[best][n_cells] * n_cells:.1f} x chance); "
        f"restricted to the {N_OBJECTS} objects of the scene it picks the target in "
        f"{rows[best]['scene']:.1%} (chance {1 / N_OBJECTS:.0%})."
    )

    # The figure: accuracy against J, and the first scene with the EEG-VID posterior.
    fig = Figure(figsize=(12, 4.8), layout="constrained")
    ax_j, ax_scene = fig.subplots(1, 2, width_ratios=[1, 1.3])
    js = np.asarray(J_VALUES)
    for name in names:
        ax_j.plot(js, [rows[name][j] for j in J_VALUES], "o-", label=name)
    ax_j.plot(js, 1 / js, "k--", label="chance 1/J")
    ax_j.set_xscale("log", base=2)
    ax_j.set_xticks(js, [str(j) for j in J_VALUES])
    ax_j.set_ylim(0, 1)
    ax_j.set_xlabel("candidate cells J (48 = no constraint)")
    ax_j.set_ylabel("trial selection accuracy")
    ax_j.set_title("Candidate-constrained selection")
    ax_j.legend()
    selector = selectors["EEG-VID"]
    i = 0
    scores = selector.cell_scores(X_sel[i : i + 1])[0]
    posterior = np.exp(scores - np.nanmax(scores))
    posterior /= np.nansum(posterior)
    chosen = int(selector.predict(X_sel[i : i + 1], [scene_cells[i]])[0])
    plot_selection(
        session.scenes[usable[i]].image,
        posterior,
        scene_cells[i],
        chosen,
        grid_shape=GRID,
        true=int(target[usable[i]]),
        masks=masks[usable[i]],
        ax=ax_scene,
    )
    path = out / "target_selection.png"
    fig.savefig(path, dpi=100)
    print(f"figure saved to {path}")
    print(f"total time: {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
