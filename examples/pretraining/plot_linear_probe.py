"""
Linear probe on Stage 1 embeddings
==================================

How much class information does Stage 1 put into a backbone's embeddings? A
logistic regression is fitted on the embeddings of three Stage 1 stacks of the
same EEGNet (:class:`~skeegvid.TLPPretrainer` on ``"EEGNetv4"``, latent size
32) and scored on a held-out recording day:

* ``untrained``: the stack at its random initialisation (one epoch at
  ``lr=0``: no weight moves, only the BatchNorm statistics follow the data),
  the floor any pretraining must beat;
* ``latent only``: Stage 1 without labels (``lambda_cls=0``), latent
  prediction of the next 1-s window against an EMA target;
* ``TLP``: Stage 1 as in the study (``lambda_cls=0.1``, weak label guidance).

Data: the VIG-48 simulator on a 2 x 4 grid (8 classes, chance 12.5 %), 96
cues of 3-6 s a day, trained on days 0-1 and tested on day 2 (a cross-day
split: gains, offsets and gaze calibration change between days).

Measured at the default size (seeds 0-1, 15 Stage 1 epochs; 97 s on 2 busy
CPU cores with 1 torch thread), mean window / trial accuracy: untrained 66.5 /
73.0 %, latent only 58.1 / 59.4 %, TLP 77.6 / 80.7 %. With weak label
guidance Stage 1 makes the embeddings more linearly decodable (+11 points of
window accuracy, both seeds); latent prediction alone, at this budget, makes
them less so (an earlier run with 20 epochs had it 6.5 points above the
untrained stack). Two seeds and ~400 test windows: about 2 points of sampling
error per number.
"""

# %%
# Settings
# --------
# ``SKEEGVID_EXAMPLE_SIZE``: ``tiny`` (a smoke test, numbers meaningless),
# ``default``, ``full`` (192 cues a day, 4 days, 100 epochs, seeds 0-4;
# meant for a GPU, ``SKEEGVID_DEVICE=cuda``).
import os
import time

import numpy as np
import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
DEVICE = os.environ.get("SKEEGVID_DEVICE", "cpu")
SIZES = {
    "tiny": dict(n_days=3, n_trials_per_day=24, max_epochs=2, seeds=(0,)),
    "default": dict(n_days=3, n_trials_per_day=96, max_epochs=15, seeds=(0, 1)),
    "full": dict(n_days=4, n_trials_per_day=192, max_epochs=100, seeds=(0, 1, 2, 3, 4)),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
start = time.perf_counter()
GRID = (2, 4)

# %%
# Data and preprocessing
# ----------------------
# The study's preprocessing is fitted on the training days only.
from skeegvid import TLPPretrainer, make_preprocessing
from skeegvid.datasets import simulate_vig48

sim = simulate_vig48(
    n_days=size["n_days"],
    n_trials_per_day=size["n_trials_per_day"],
    grid_shape=GRID,
    signal_strength=1.0,
    random_state=0,
)
test_day = sim.day.max()
train = sim.day != test_day
X_train = [x for x, keep in zip(sim.X, train) if keep]  # cues of 3-6 s: a list
X_test = [x for x, keep in zip(sim.X, train) if not keep]
y_train, y_test = sim.y[train], sim.y[~train]
prep = make_preprocessing(sim.sfreq).fit(X_train, y_train)
X_train, X_test = prep.transform(X_train), prep.transform(X_test)
chance = 1 / (GRID[0] * GRID[1])
print(f"{len(y_train)} training cues, {len(y_test)} test cues; size {SIZE!r}")
print(f"chance: {chance:.1%} (window and trial level)")

# %%
# The probe
# ---------
# ``transform`` gives one embedding per trial (the mean over its windows of
# ``[S_t, c_t, w_t]``), ``transform_windows`` one per 1-s window, each on its
# own history; ``window_trial_index`` says which trial each window came from.
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler


def probe_score(Z_train, y_train, Z_test, y_test):
    """Test accuracy of a standardised logistic regression on embeddings."""
    probe = make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=2000))
    return probe.fit(Z_train, y_train).score(Z_test, y_test)


ARMS = {  # name -> TLPPretrainer parameters on top of the common ones
    "untrained": dict(lr=0.0, max_epochs=1),
    "latent only": dict(lambda_cls=0.0, lr=1e-3),
    "TLP": dict(lambda_cls=0.1, lr=1e-3),
}

# %%
# Three Stage 1 stacks per seed
# -----------------------------
# Stage 1 trains all its epochs (``patience=None``): its validation loss is
# not a measure of what the probe needs.
header = f"{'Stage 1 stack':<13} {'seed':>4} {'window':>8} {'trial':>8} {'epochs':>6}"
print(header)
print("-" * len(header))
results = {arm: [] for arm in ARMS}
for seed in size["seeds"]:
    for arm, params in ARMS.items():
        params = {"max_epochs": size["max_epochs"], **params}
        pre = TLPPretrainer(
            "EEGNetv4",
            sfreq=sim.sfreq,
            latent_dim=32,
            patience=None,
            device=DEVICE,
            random_state=seed,
            verbose=0,
            **params,
        ).fit(X_train, y_train)
        trial = probe_score(pre.transform(X_train), y_train, pre.transform(X_test), y_test)
        window = probe_score(
            pre.transform_windows(X_train),
            y_train[pre.window_trial_index(X_train)],
            pre.transform_windows(X_test),
            y_test[pre.window_trial_index(X_test)],
        )
        results[arm].append((window, trial))
        print(f"{arm:<13} {seed:>4} {window:>8.1%} {trial:>8.1%} {len(pre.history_):>6}")

# %%
# Paired differences
# ------------------
# The seed sets the network's initialisation, the validation split and the
# shuffling; the data are fixed, so the arms are compared seed by seed.
for a, b in [("TLP", "untrained"), ("latent only", "untrained"), ("TLP", "latent only")]:
    diff = np.asarray(results[a]) - np.asarray(results[b])
    wins = int(np.sum(diff[:, 0] > 0))
    print(
        f"{a} - {b}: window {100 * diff[:, 0].mean():+.1f} pts, trial "
        f"{100 * diff[:, 1].mean():+.1f} pts (window higher in {wins} of {len(diff)} seeds)"
    )
mean = {arm: np.mean(rows, axis=0)[0] for arm, rows in results.items()}
print(
    f"Reading: random EEGNet features already sit {100 * (mean['untrained'] - chance):.0f} "
    "pts above chance; at window level Stage 1 moves the probe by "
    f"{100 * (mean['latent only'] - mean['untrained']):+.1f} pts without labels and by "
    f"{100 * (mean['TLP'] - mean['untrained']):+.1f} pts with weak label guidance (TLP)."
)
print(f"total time: {time.perf_counter() - start:.0f} s")
