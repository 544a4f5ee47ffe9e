"""
Per-user calibration
====================

A decoder trained on one user meets a new one. The study adapts it with a
short calibration session and **Stage 2 only**: Stage 1 is not re-run.
:func:`skeegvid.calibrate` does that: it reuses the fitted pretrainer as it
is and, with ``warm_start=True``, starts Stage 2 from the decoder's
fine-tuned weights. The input decoder is left unchanged.

Data: two simulated users (the simulator's ``random_state`` draws another set
of channel gains, offsets, noise, saccade timing and gaze calibration, our
stand-in for another person), a 2 x 4 grid (chance 12.5 %), cues of 3-6 s. User A gives three
days of training cues; user B one calibration day and one test day. Three
decoders are scored on B's test day:

* A's decoder as it is (no calibration);
* A's decoder calibrated on B's calibration day;
* a decoder trained from scratch on B's calibration day alone.
"""

# %%
# Settings and the two users
# --------------------------
import os

import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
SIZES = {
    "tiny": dict(n_a=16, n_b=16, stage1=1, stage2=2, calib=2),
    "default": dict(n_a=64, n_b=48, stage1=10, stage2=15, calib=10),
    "full": dict(n_a=192, n_b=48, stage1=100, stage2=100, calib=50),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
print(f"size {SIZE!r}: {size}")

from skeegvid import make_preprocessing
from skeegvid.datasets import simulate_vig48

common = dict(grid_shape=(2, 4))
user_a = simulate_vig48(n_days=3, n_trials_per_day=size["n_a"], random_state=0, **common)
user_b = simulate_vig48(n_days=2, n_trials_per_day=size["n_b"], random_state=1, **common)
sfreq = user_a.sfreq
X_a, y_a = user_a.X, user_a.y
X_cal = [x for x, d in zip(user_b.X, user_b.day) if d == 0]  # variable-length cues: lists
X_test = [x for x, d in zip(user_b.X, user_b.day) if d == 1]
y_cal, y_test = user_b.y[user_b.day == 0], user_b.y[user_b.day == 1]

# %%
# The preprocessing's channel standardisation is fitted per user, on that
# user's own training or calibration trials (it never sees the test day).
prep_a = make_preprocessing(sfreq).fit(X_a)
prep_b = make_preprocessing(sfreq).fit(X_cal)
X_a, X_cal, X_test = prep_a.transform(X_a), prep_b.transform(X_cal), prep_b.transform(X_test)
print(f"user A: {len(y_a)} training cues; user B: {len(y_cal)} calibration, {len(y_test)} test")

# %%
# User A's decoder
# ----------------
# TLP-EEGNet, both stages, on user A.
from skeegvid import EEGVIDClassifier, TLPPretrainer

common_fit = dict(sfreq=sfreq, lr=1e-3, patience=None, random_state=0, verbose=0)
decoder = EEGVIDClassifier(
    "EEGNetv4",
    pretrain=TLPPretrainer("EEGNetv4", max_epochs=size["stage1"], **common_fit),
    max_epochs=size["stage2"],
    **common_fit,
).fit(X_a, y_a)

# %%
# Calibrate on user B
# -------------------
# ``max_epochs`` (and any other parameter) can be overridden for the
# calibration fit.
from skeegvid import calibrate

calibrated = calibrate(decoder, X_cal, y_cal, max_epochs=size["calib"])
scratch = EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=size["stage2"], **common_fit).fit(
    X_cal, y_cal
)

print(f"{'decoder on user B':<34} {'trial':>7} {'window':>7}")
for name, model in [
    ("user A's, not calibrated", decoder),
    ("user A's, calibrated (Stage 2)", calibrated),
    ("user B's calibration day only", scratch),
]:
    print(
        f"{name:<34} {model.score(X_test, y_test):>7.1%} "
        f"{model.score_windows(X_test, y_test):>7.1%}"
    )
print(f"{'chance':<34} {0.125:>7.1%} {0.125:>7.1%}")
print(f"calibration: {len(calibrated.history_)} Stage 2 epochs, Stage 1 not re-run")

# %%
# Reading the table
# -----------------
# Measured at the default size (80 s on 2 busy CPU cores): user A's decoder
# reached 97.9 % of user B's test trials without calibration, 89.6 % after
# it, and a decoder trained on B's 48 calibration cues alone 43.8 % (chance
# 12.5 %). On this simulator another ``random_state`` is not much of another
# person, so A's decoder already transfers, and 10 epochs at lr 1e-3 on 48
# cues cost accuracy: try ``lr=1e-4`` (the study's Stage 2 rate) or fewer
# epochs, and keep a held-out day to check. Training from scratch on the
# calibration day alone is the baseline calibration has to beat, and it does.
