"""
TLP-EEGNet against plain EEGNet on BCI IV-2b
============================================

The study's central comparison on real motor-imagery EEG: the same EEGNet
trained with and without Stage 1. Both arms use the same
``EEGVIDClassifier("EEGNetv4")`` code path: ``pretrain=False`` is plain
EEGNet; TLP-EEGNet first runs Stage 1 (:class:`~skeegvid.TLPPretrainer`) and
then fine-tunes the pretrained body under EEGNet's original, freshly
initialised head with exactly the plain arm's Stage 2 settings.

**Data.** BCI Competition IV 2b (left vs right hand motor imagery, channels
C3, Cz, C4 at 250 Hz, 4-s trials; MOABB's ``BNCI2014_004``), read by
:func:`skeegvid.datasets.load_bciciv2b` from the local export in the data
folder: ``$SKEEGVID_DATA/bciciv2b`` (default ``../shared/data/bciciv2b``
next to the checkout), 45 files ``B0101T.mat`` ... ``B0905E.mat``. skeegvid
downloads nothing; without the files this example says where it looked and
stops.

**Protocol.** At the default size: subjects 1 and 2, each subject's training
sessions 01T-03T pooled for training and session 04E for testing (the study's
pooled cross-session protocol on two of its nine subjects), one seed, a few
epochs. Chance is 50 %. This is a minutes-long illustration, not the study's
budget: the measured table over all nine subjects, with seeds, paired
intervals and a compute-matched arm, is on the :doc:`/benchmarks` pages. There,
at a CPU budget, Stage 1 did not reproduce the study's +6.41-point gain.
"""

# %%
# Settings
# --------
# ``SKEEGVID_EXAMPLE_SIZE``: ``tiny``, ``default`` or ``full`` (all nine
# subjects, 01T-03T -> 04E-05E, seeds 0-4, up to 300 epochs with early
# stopping; meant for a GPU, ``SKEEGVID_DEVICE=cuda``).
import os
import sys
import time

import numpy as np
import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
DEVICE = os.environ.get("SKEEGVID_DEVICE", "cpu")
SIZES = {
    "tiny": dict(subjects=[1], test=["04E"], stage1=1, stage2=1, patience=None, seeds=[0]),
    "default": dict(subjects=[1, 2], test=["04E"], stage1=6, stage2=8, patience=None, seeds=[0]),
    "full": dict(
        subjects=list(range(1, 10)),
        test=["04E", "05E"],
        stage1=300,
        stage2=300,
        patience=30,
        seeds=[0, 1, 2, 3, 4],
    ),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
print(f"size {SIZE!r}: {size}")

# %%
# The data, if they are there
# ---------------------------
# :func:`skeegvid.config.data_dir` looks at ``$SKEEGVID_DATA``, then
# ``../shared/data``; the message says what it expected.
from skeegvid.config import data_dir

try:
    folder = data_dir(subfolder="bciciv2b")
except FileNotFoundError as err:
    print(err)
    print("BCI IV-2b is not on this machine: nothing to run, stopping.")
    sys.exit(0)

from skeegvid.datasets import load_bciciv2b

start = time.perf_counter()
X_train, y_train, meta_train = load_bciciv2b(size["subjects"], ["01T", "02T", "03T"])
X_test, y_test, meta_test = load_bciciv2b(size["subjects"], size["test"])
print(f"BCI IV-2b from {folder}: subjects {size['subjects']}")
print(f"train {X_train.shape} (01T-03T), test {X_test.shape} ({'+'.join(size['test'])})")

# %%
# Two arms per seed
# -----------------
# The preprocessing (:func:`~skeegvid.make_preprocessing`) is the same in both
# arms. Stage 1 trains all its epochs at lr 1e-3; Stage 2 is short, at lr 1e-3,
# in both arms.
from sklearn.metrics import log_loss

from skeegvid import EEGVIDClassifier, TLPPretrainer, make_pipeline, make_preprocessing


def make_arm(name, seed):
    pretrain = False  # plain EEGNet: Stage 2 only
    if name == "TLP-EEGNet":
        pretrain = TLPPretrainer(
            "EEGNetv4",
            sfreq=250.0,
            lr=1e-3,
            max_epochs=size["stage1"],
            patience=None,
            device=DEVICE,
            random_state=seed,
            verbose=0,
        )
    decoder = EEGVIDClassifier(
        "EEGNetv4",
        pretrain=pretrain,
        sfreq=250.0,
        lr=1e-3,
        max_epochs=size["stage2"],
        patience=size["patience"],
        device=DEVICE,
        random_state=seed,
        verbose=0,
    )
    return make_pipeline(make_preprocessing(250.0), decoder)


header = f"{'model':<11} {'seed':>4} {'window':>8} {'trial':>8} {'win CE':>7} {'time':>6}"
print(header)
print("-" * len(header))
results = {"EEGNet": [], "TLP-EEGNet": []}
for seed in size["seeds"]:
    for name in results:
        tic = time.perf_counter()
        clf = make_arm(name, seed).fit(X_train, y_train)
        proba = clf.predict_proba_windows(X_test)
        y_windows = y_test[clf.window_trial_index(X_test)]
        window = clf.score_windows(X_test, y_test)
        trial = clf.score(X_test, y_test)
        ce = log_loss(y_windows, proba, labels=clf.classes_)
        results[name].append((window, trial, ce))
        print(
            f"{name:<11} {seed:>4} {window:>8.1%} {trial:>8.1%} {ce:>7.3f} "
            f"{time.perf_counter() - tic:>5.0f}s"
        )

# %%
# The paired difference
# ---------------------
# A TLP variant is compared only with its own plain backbone, seed by seed
# (same initialisation, validation split and shuffling).
diff = np.asarray(results["TLP-EEGNet"]) - np.asarray(results["EEGNet"])
for seed, d in zip(size["seeds"], diff):
    print(
        f"TLP - plain, seed {seed}: window {100 * d[0]:+.1f} pts, trial {100 * d[1]:+.1f} pts, "
        f"window cross-entropy {d[2]:+.3f}"
    )
print("chance: 50.0%; the study's pooled gain for EEGNet on 2b: +6.41 pts (window level)")
print(f"total time: {time.perf_counter() - start:.0f} s")
