"""
Candidate-constrained target selection
======================================

A weak 48-way decoder makes a strong selector. The assistive loop of the
study, on simulated data and offline (no network, no model weights):

1. simulate one user's VIG-48 EEG (gaze on a 6 x 8 grid, 4-s cues from 2
   recording days): 192 calibration cues (4 per cell) and 96 selection cues,
   each with a tabletop scene of J = 4 objects, the target in the cue's cell;
2. fit two EEG decoders on the calibration cues: EEG-VID
   (:class:`~skeegvid.EEGVIDClassifier`, both stages, a small encoder) and a
   classical reference (each channel's mean 1-s window shape and a logistic
   regression);
3. segment each scene (:class:`~skeegvid.selection.ClassicalSegmenter`), map
   every object to the grid cell holding most of its pixels
   (:func:`~skeegvid.selection.masks_to_cells`), and let
   :class:`~skeegvid.CandidateSelector` pick the candidate whose cell the
   decoder scores highest;
4. compare the accuracy with chance 1 / J, for the scenes and for J = 2 ... 48
   candidate cells drawn at random around the target (J = 48: every cell, the
   decoder's plain Top-1).

Measured at the default size (seed 0, 111 s on 2 busy CPU cores with one
torch thread): EEG-VID's unconstrained 48-way argmax is right for 14.6 % of
the cues (7 x chance), yet among the 4 objects of a scene it picks the target
in 55.2 % of the cues and 56.8 % of the 1-s windows (chance 25 %). The fewer
the candidates, the higher the accuracy.
"""

# %%
# Settings
# --------
# ``SKEEGVID_EXAMPLE_SIZE``: ``tiny``, ``default`` or ``full`` (480
# calibration and 192 selection cues, 60 + 100 epochs).
import os
import time

import matplotlib.pyplot as plt
import numpy as np
import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
DEVICE = os.environ.get("SKEEGVID_DEVICE", "cpu")
SIZES = {
    "tiny": dict(n_train=192, n_select=16, stage1_epochs=1, stage2_epochs=1),
    "default": dict(n_train=192, n_select=96, stage1_epochs=10, stage2_epochs=25),
    "full": dict(n_train=480, n_select=192, stage1_epochs=60, stage2_epochs=100),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
start = time.perf_counter()
GRID, SFREQ, N_OBJECTS = (6, 8), 256.0, 4
J_VALUES = (2, 4, 8, 16, GRID[0] * GRID[1])

# %%
# A simulated session, and its scenes segmented
# ---------------------------------------------
# The segmenter numbers objects its own way, so the target's index is looked
# up by cell. Scenes where the segmenter missed the target, or where an object
# sits in a cell the decoders never saw, are left out.
from skeegvid.datasets.scenes import simulate_selection_session
from skeegvid.selection import ClassicalSegmenter, masks_to_cells

session = simulate_selection_session(
    n_trials=size["n_select"],
    n_train_trials=size["n_train"],
    n_objects=N_OBJECTS,
    grid_shape=GRID,
    random_state=0,
    signal_strength=1.5,
    n_days=2,
    fixed_duration=4.0,
    sfreq=SFREQ,
)
segmenter = ClassicalSegmenter()
masks = [segmenter.segment(scene.image) for scene in session.scenes]
cells = [masks_to_cells(m, GRID) for m in masks]
target = np.array(
    [int(np.flatnonzero(c == y)[0]) if y in c else -1 for c, y in zip(cells, session.y)]
)
known = np.unique(session.y_train)
usable = np.flatnonzero((target >= 0) & np.array([np.isin(c, known).all() for c in cells]))
X_sel, y_sel = session.X[usable], session.y[usable]
scene_cells = [cells[i] for i in usable]
print(
    f"{len(session.y_train)} calibration cues, {len(session.y)} selection cues with "
    f"{N_OBJECTS}-object scenes; size {SIZE!r}"
)
print(f"the segmenter found the target in {np.sum(target >= 0)} of {len(target)} scenes")

# %%
# Two decoders
# ------------
# The demo's small EEG-VID encoder, trained briefly, and a classical reference.
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import FunctionTransformer, StandardScaler

from skeegvid import EEGVIDClassifier, TLPPretrainer, make_pipeline, make_preprocessing


def window_shape(X, window_size=256, n_bins=16):
    """Per channel, the mean over a trial's 1-s windows of the window binned in time."""
    X = np.asarray(X)
    n_windows = X.shape[-1] // window_size
    X = X[..., : n_windows * window_size]
    X = X.reshape(len(X), X.shape[1], n_windows, n_bins, window_size // n_bins)
    return X.mean(axis=(2, 4)).reshape(len(X), -1)


small = dict(
    sfreq=SFREQ,
    latent_dim=64,
    module_kwargs=dict(emb_dim=32, n_layers=1, pool=8),
    device=DEVICE,
    random_state=0,
    verbose=0,
)
stage1 = TLPPretrainer("eegvid", lr=1e-3, max_epochs=size["stage1_epochs"], patience=None, **small)
decoders = {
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

# %%
# Selection accuracy against the number of candidates
# ---------------------------------------------------
# ``CandidateSelector.score`` takes, per trial, the candidates' cells and the
# index of the true one. Random candidate sets of J cells around the target
# show how accuracy falls as J grows.
from skeegvid import CandidateSelector

rng = np.random.default_rng(0)


def random_candidates(y, n_candidates):
    """Per trial, ``n_candidates`` distinct known cells holding the target, shuffled."""
    sets, truth = [], []
    for cell in y:
        others = rng.choice(np.setdiff1d(known, [cell]), n_candidates - 1, False)
        c = rng.permutation(np.r_[cell, others])
        sets.append(c)
        truth.append(int(np.flatnonzero(c == cell)[0]))
    return sets, np.asarray(truth)


candidate_sets = {j: random_candidates(y_sel, j) for j in J_VALUES[:-1]}
candidate_sets[J_VALUES[-1]] = ([known] * len(y_sel), np.searchsorted(known, y_sel))
rows, selectors = {}, {}
for name, decoder in decoders.items():
    selector = CandidateSelector(decoder, grid_shape=GRID).fit(session.X_train, session.y_train)
    selectors[name] = selector
    res = {j: selector.score(X_sel, t, c) for j, (c, t) in candidate_sets.items()}
    res["scene"] = selector.score(X_sel, target[usable], scene_cells)
    try:  # the window-level endpoint needs the decoder's window methods
        res["scene windows"] = selector.score_windows(X_sel, target[usable], scene_cells)
    except AttributeError:
        res["scene windows"] = np.nan
    rows[name] = res

print(f"{'candidates':<26}{'chance':>8}" + "".join(f"{n:>17}" for n in rows))


def line(label, chance, key):
    values = [rows[n][key] for n in rows]
    cells_ = "".join(f"{'n/a':>17}" if np.isnan(v) else f"{v:>17.1%}" for v in values)
    print(f"{label:<26}{chance:>8.1%}{cells_}")


line(f"scenes, J={N_OBJECTS} (trial)", 1 / N_OBJECTS, "scene")
line(f"scenes, J={N_OBJECTS} (1-s window)", 1 / N_OBJECTS, "scene windows")
for j in J_VALUES:
    line(f"random cells, J={j}" if j < J_VALUES[-1] else f"all {j} cells (Top-1)", 1 / j, j)
best = max(rows, key=lambda n: rows[n]["scene"])
print(
    f"Reading: with {best}, the unconstrained 48-way argmax is right for "
    f"{rows[best][J_VALUES[-1]]:.1%} of the cues; restricted to the {N_OBJECTS} objects "
    f"of the scene it picks the target in {rows[best]['scene']:.1%} (chance 25%)."
)

# %%
# The figure
# ----------
# Left: accuracy against J. Right: the first scene, the EEG-VID posterior over
# the grid, the candidates and the choice
# (:func:`skeegvid.selection.plot.plot_selection`).
from skeegvid.selection.plot import plot_selection

fig, (ax_j, ax_scene) = plt.subplots(
    1, 2, figsize=(12, 4.8), width_ratios=[1, 1.3], layout="constrained"
)
js = np.asarray(J_VALUES)
for name in rows:
    ax_j.plot(js, [rows[name][j] for j in J_VALUES], "o-", label=name)
ax_j.plot(js, 1 / js, "k--", label="chance 1/J")
ax_j.set_xscale("log", base=2)
ax_j.set_xticks(js, [str(j) for j in J_VALUES])
ax_j.set_ylim(0, 1)
ax_j.set_xlabel("candidate cells J (48 = no constraint)")
ax_j.set_ylabel("trial selection accuracy")
ax_j.legend()
selector, i = selectors["EEG-VID"], 0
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
plt.show()
print(f"total time: {time.perf_counter() - start:.0f} s")
