"""
Semi-supervised Stage 1: pretraining on EEG nobody labelled
===========================================================

Only a quarter of the training cues keep their label here; the rest are
marked ``-1``, scikit-learn's convention for an unlabelled sample
(``SelfTrainingClassifier``, ``LabelPropagation``). Three decoders are compared
on a held-out recording day:

* ``plain`` -- EEGNet trained on the labelled quarter alone (it cannot use the
  unlabelled cues);
* ``TLP semi`` -- :class:`~skeegvid.EEGVIDClassifier` with Stage 1: latent
  prediction learns from every training cue, the weak label guidance and
  Stage 2 from the labelled ones;
* ``TLP + test EEG`` -- the same, with the test day's EEG added unlabelled to
  Stage 1 (transductive: a new session adapts before any calibration). Its
  labels are never given to ``fit``; normalisation, the validation split and
  checkpoint selection come from the labelled training cues only.

Data: the built-in VIG-48 simulator on a 2 x 4 grid (8 classes, chance
12.5 %); days 0-1 train, day 2 tests. On real data the protocols do the same
with ``skeegvid benchmark --label-fraction 0.25 --stage1-data train,train+test``.
"""

# %%
# Sizes: ``SKEEGVID_EXAMPLE_SIZE=tiny`` is a smoke test (numbers meaningless),
# ``default`` runs in about a minute on 2 CPU cores, ``full`` is meant for a GPU.
from __future__ import annotations

import os
import time
import warnings

import numpy as np

SIZES = {
    "tiny": dict(n_trials_per_day=24, max_epochs=2, seeds=(0,)),
    "default": dict(n_trials_per_day=96, max_epochs=20, seeds=(0,)),
    "full": dict(n_trials_per_day=192, max_epochs=100, seeds=(0, 1, 2)),
}
SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
if SIZE not in SIZES:
    raise SystemExit(f"SKEEGVID_EXAMPLE_SIZE must be one of {sorted(SIZES)}, got {SIZE!r}")
LABEL_FRACTION = 0.25
start = time.perf_counter()

import torch

torch.set_num_threads(int(os.environ.get("SKEEGVID_THREADS", "1")))

from skeegvid import EEGVIDClassifier, make_preprocessing
from skeegvid.datasets import simulate_vig48
from skeegvid.labels import UNLABELED

# %%
# Simulate three days and hide three quarters of the training labels
# ------------------------------------------------------------------
size = SIZES[SIZE]
sim = simulate_vig48(
    n_days=3, n_trials_per_day=size["n_trials_per_day"], grid_shape=(2, 4), random_state=0
)
train = sim.day != 2
X_train = [x for x, keep in zip(sim.X, train, strict=True) if keep]
X_test = [x for x, keep in zip(sim.X, train, strict=True) if not keep]
y_train, y_test = sim.y[train], sim.y[~train]

rng = np.random.default_rng(0)
hidden = np.ones(len(y_train), dtype=bool)
for cell in np.unique(y_train):  # keep a quarter of every class (at least one cue)
    cues = np.flatnonzero(y_train == cell)
    n_keep = max(1, round(LABEL_FRACTION * len(cues)))
    hidden[rng.choice(cues, n_keep, replace=False)] = False
y_partial = y_train.copy()
y_partial[hidden] = UNLABELED
print(
    f"{len(y_train)} training cues, {int((~hidden).sum())} labelled "
    f"({LABEL_FRACTION:.0%}); {len(y_test)} test cues; size {SIZE!r}; chance 12.5%"
)

# %%
# Fit the three decoders
# ----------------------
# One preprocessing for all, fitted on the labelled training cues: the
# standardiser reads the ``-1`` markers and leaves the unlabelled cues out.
prep = make_preprocessing(sim.sfreq).fit(X_train, y_partial)
Z_train, Z_test = prep.transform(X_train), prep.transform(X_test)


def decoder(pretrain: bool, seed: int) -> EEGVIDClassifier:
    return EEGVIDClassifier(
        "EEGNetv4",
        pretrain=pretrain,
        sfreq=sim.sfreq,
        latent_dim=32,
        lr=1e-3,
        max_epochs=size["max_epochs"],
        patience=size["max_epochs"],
        random_state=seed,
        verbose=0,
    )


arms = {
    "plain": lambda s: decoder(False, s).fit(
        [z for z, h in zip(Z_train, hidden, strict=True) if not h], y_train[~hidden]
    ),
    "TLP semi": lambda s: decoder(True, s).fit(Z_train, y_partial),
    "TLP + test EEG": lambda s: decoder(True, s).fit(
        list(Z_train) + list(Z_test),
        np.concatenate([y_partial, np.full(len(y_test), UNLABELED)]),
    ),
}
scores = {name: [] for name in arms}
print(f"\n{'decoder':<15} {'seed':>4} {'window':>8} {'trial':>8}")
for seed in size["seeds"]:
    for name, fit in arms.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            clf = fit(seed)
        window, trial = clf.score_windows(Z_test, y_test), clf.score(Z_test, y_test)
        scores[name].append((window, trial))
        print(f"{name:<15} {seed:>4} {window:>8.1%} {trial:>8.1%}", flush=True)

# %%
# Compare
# -------
import matplotlib.pyplot as plt

means = {name: np.mean(rows, axis=0) for name, rows in scores.items()}
fig, ax = plt.subplots(figsize=(5.5, 3.2))
x = np.arange(len(means))
ax.bar(x - 0.18, [100 * m[0] for m in means.values()], 0.36, label="window")
ax.bar(x + 0.18, [100 * m[1] for m in means.values()], 0.36, label="trial")
ax.axhline(12.5, color="k", ls="--", lw=1, label="chance")
ax.set_xticks(x, list(means))
ax.set_ylabel("test-day accuracy (%)")
ax.set_title(f"{LABEL_FRACTION:.0%} of the training cues labelled")
ax.legend(fontsize=8)
fig.tight_layout()

for name in ("TLP semi", "TLP + test EEG"):
    diff = 100 * (means[name] - means["plain"])
    print(f"{name} - plain: window {diff[0]:+.1f} pts, trial {diff[1]:+.1f} pts")
print(f"total time: {time.perf_counter() - start:.0f} s")
