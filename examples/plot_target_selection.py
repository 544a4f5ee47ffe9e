"""
Candidate-constrained target selection, offline (SPEC §8)
=========================================================

The whole assistive loop on simulated data, without network or model weights:

1. simulate a user's VIG-48 EEG (gaze on a 6 x 8 grid) and a tabletop scene
   per trial, the target object sitting in the EEG trial's cell;
2. fit an EEG decoder on calibration trials;
3. segment each scene with :class:`~skeegvid.selection.ClassicalSegmenter`
   and map every object to the grid cell holding most of its pixels;
4. choose, per trial, the candidate whose cell the decoder scores highest;
5. report selection accuracy against chance (1 / J) and draw one trial.

Run ``python examples/plot_target_selection.py [figure.png]``.
"""

# %%
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer, StandardScaler

from skeegvid.datasets.scenes import simulate_selection_session
from skeegvid.plot_selection import plot_selection
from skeegvid.selection import CandidateSelector, ClassicalSegmenter, masks_to_cells

GRID = (6, 8)
SFREQ = 256.0
out = (
    Path(sys.argv[1])
    if len(sys.argv) > 1
    else Path(tempfile.gettempdir()) / "skeegvid_target_selection.png"
)

# %%
# Simulate one user: 192 calibration trials and 48 selection trials of 4 s,
# each selection trial with a scene of J = 4 objects.
session = simulate_selection_session(
    n_trials=48,
    n_train_trials=192,
    n_objects=4,
    grid_shape=GRID,
    random_state=42,
    n_days=2,
    fixed_duration=4.0,
    sfreq=SFREQ,
)
print(f"EEG: {session.X_train.shape[0]} calibration + {session.X.shape[0]} selection trials")


# %%
# The decoder: EEG-VID when available, otherwise a small linear baseline.
def gaze_step_features(X, sfreq=SFREQ):
    """Per channel, the mean after the cue's saccade minus the first 100 ms.

    Gaze direction shows as a sustained EOG offset on AF7/AF8 (horizontal:
    opposite signs, vertical: same sign), so the step from the pre-cue level
    carries the cell. Band power would not: it loses the sign.
    """
    X = np.asarray(X)
    base = X[:, :, : int(0.1 * sfreq)].mean(-1)
    step = X[:, :, int(0.4 * sfreq) :].mean(-1) - base
    return np.column_stack([step, step[:, 1] - step[:, 0], step[:, 0] + step[:, 1]])


try:
    from skeegvid.classifier import EEGVIDClassifier
except ImportError:
    EEGVIDClassifier = None

if EEGVIDClassifier is not None:
    decoder = EEGVIDClassifier(grid_shape=GRID)
    if "max_epochs" in decoder.get_params():
        decoder.set_params(max_epochs=5)  # a short demo run, not a benchmark
    print("decoder: skeegvid.EEGVIDClassifier (max_epochs=5)")
else:
    decoder = make_pipeline(
        FunctionTransformer(gaze_step_features),
        StandardScaler(),
        LogisticRegression(C=10.0, max_iter=2000),
    )
    print(
        "decoder: skeegvid.EEGVIDClassifier is not importable here; falling back to "
        "LogisticRegression on gaze-step (EOG offset) features"
    )

selector = CandidateSelector(decoder, grid_shape=GRID).fit(session.X_train, session.y_train)

# %%
# Segment every scene and map each object to a grid cell. The segmenter
# numbers objects its own way, so the target's index is looked up by cell.
segmenter = ClassicalSegmenter()
masks = [segmenter.segment(scene.image) for scene in session.scenes]
cells = [masks_to_cells(m, GRID) for m in masks]
found = [
    sorted(c.tolist()) == sorted(s.cells.tolist())
    for c, s in zip(cells, session.scenes, strict=True)
]
print(f"segmentation recovered every object in {np.mean(found):.0%} of the scenes")
target = np.array(
    [
        int(np.flatnonzero(c == y)[0]) if y in c else -1
        for c, y in zip(cells, session.y, strict=True)
    ]
)
usable = target >= 0  # scenes where the segmenter found the target at all

# %%
# Select and score.
X_sel = session.X[usable]
cand = [c for c, u in zip(cells, usable, strict=True) if u]
accuracy = selector.score(X_sel, target[usable], cand)
chance = selector.chance_level(cand)
print(f"trial-level selection accuracy: {accuracy:.1%} (chance {chance:.1%}, J = 4)")
try:
    window_acc = selector.score_windows(X_sel, target[usable], cand)
    print(f"window-level selection accuracy (SPEC §8 endpoint): {window_acc:.1%}")
except AttributeError as exc:
    print(f"window-level selection skipped: {exc}")

# %%
# Draw the first trial: the decoded posterior over the grid, the candidate
# cells, the chosen object (green) and, if different, the true one (red).
i = int(np.flatnonzero(usable)[0])
scores = selector.cell_scores(session.X[i : i + 1])[0]
posterior = np.exp(scores - np.nanmax(scores))
posterior /= np.nansum(posterior)
chosen = int(selector.predict(session.X[i : i + 1], [cells[i]])[0])
fig = plot_selection(
    session.scenes[i].image,
    posterior,
    cells[i],
    chosen,
    grid_shape=GRID,
    true=int(target[i]),
    masks=masks[i],
)
fig.savefig(out, dpi=100)
print(f"figure saved to {out}")
