"""
Quick start: both stages on simulated recordings
================================================

Fit EEG-VID's two stages on an EEGNet backbone ("TLP-EEGNet"), decide per
1-s window and per trial, and look at the training curves.

The data come from skeegvid's built-in simulator of the visual-intention task
(:func:`skeegvid.datasets.simulate_vig48`): 4 channels at 256 Hz, cues of 4 s
towards the cells of a 2 x 2 grid, three recording days. We train on days 0
and 1 and test on day 2. Nothing is downloaded.
"""

# %%
# Settings
# --------
# ``SKEEGVID_EXAMPLE_SIZE`` picks the size: ``tiny`` checks that every step
# runs (seconds; the numbers mean nothing), ``default`` is this page, ``full``
# trains longer on more cues. One torch thread keeps the numbers reproducible.
import os

import numpy as np
import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
SIZES = {
    "tiny": dict(n_trials_per_day=16, max_epochs=2),
    "default": dict(n_trials_per_day=48, max_epochs=20),
    "full": dict(n_trials_per_day=192, max_epochs=100),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
print(f"size {SIZE!r}: {size}")

# %%
# Simulated recordings
# --------------------
# ``sim.X`` holds the trials, ``(n_trials, n_chans, n_times)``, in Volts;
# ``sim.y`` the cell of each cue and ``sim.day`` its recording day.
from skeegvid.datasets import simulate_vig48

sim = simulate_vig48(
    n_days=3,
    n_trials_per_day=size["n_trials_per_day"],
    grid_shape=(2, 2),
    fixed_duration=4.0,
    random_state=0,
)
train, test = sim.day < 2, sim.day == 2
X_train, y_train = sim.X[train], sim.y[train]
X_test, y_test = sim.X[test], sim.y[test]
print(f"train {X_train.shape}, test {X_test.shape}, sfreq {sim.sfreq} Hz")

# %%
# Two stages in one estimator
# ---------------------------
# :class:`~skeegvid.EEGVIDClassifier` runs Stage 1 (a
# :class:`~skeegvid.TLPPretrainer`: latent prediction of the next window plus
# weak label guidance) and then fine-tunes the backbone under its own head
# (Stage 2). :func:`~skeegvid.make_preprocessing` is the study's fixed
# preprocessing; :func:`skeegvid.make_pipeline` builds a Pipeline that also
# routes the per-window methods through it. ``max_epochs`` sets the time
# (the study trains to early stopping with patience 100).
from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing

budget = dict(sfreq=sim.sfreq, max_epochs=size["max_epochs"], patience=None, verbose=0)
clf = make_pipeline(
    make_preprocessing(sim.sfreq),
    EEGVIDClassifier("EEGNetv4", lr=1e-3, random_state=0, **budget),
)
clf.fit(X_train, y_train)

# %%
# Window and trial decisions
# --------------------------
# ``score`` decides per trial (the mean of its windows' log-probabilities);
# ``score_windows`` per 1-s window, the study's level. Chance is 25 %.
trial_acc = clf.score(X_test, y_test)
window_acc = clf.score_windows(X_test, y_test)
proba = clf.predict_proba_windows(X_test)
print(f"trial accuracy  {trial_acc:.1%}")
print(f"window accuracy {window_acc:.1%} over {len(proba)} windows (chance 25.0%)")
print("first window's posterior:", np.round(proba[0], 2))

# %%
# Training curves
# ---------------
# Each stage keeps skorch's history: every loss term per epoch, for the
# training and the validation trials.
# :func:`skeegvid.plotting.plot_history` draws them.
import matplotlib.pyplot as plt

from skeegvid.plotting import plot_history

decoder = clf[-1]
print(
    "Stage 1 epochs:", len(decoder.pretrainer_.history_), "Stage 2 epochs:", len(decoder.history_)
)
fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
plot_history({"Stage 1": decoder.pretrainer_.history_, "Stage 2": decoder.history_}, ax=ax)
plt.show()
