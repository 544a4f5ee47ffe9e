"""
A braindecode dataset into EEGVIDClassifier
===========================================

braindecode users hold EEG as a ``BaseConcatDataset`` of windows, made by
:func:`braindecode.datasets.create_from_X_y` from arrays or by
:func:`braindecode.preprocessing.create_windows_from_events` from recordings
(e.g. braindecode's ``MOABBDataset``). skeegvid's estimators take such a
dataset as they take arrays: ``fit(ds)`` with no ``y`` (the labels are the
windows' targets), and ``predict``, ``score``, ``transform`` and the
per-window methods on a dataset.

skeegvid decides on whole trials, each a sequence of 1-s windows (its
history), so the trials are rebuilt from the window metadata
(:mod:`skeegvid.braindecode_data`): the windows of one trial must be
contiguous, either back to back (``window_stride_samples`` equal to
``window_size_samples``) or one trial-length window. The sampling rate and
channel names come from the dataset. Predictions are one per *trial*, not per
window as with braindecode's ``EEGClassifier``.

**Data.** Simulated trials in Volts: a 10 Hz rhythm on C3 or C4 whose side
is the class (left vs right hand, a planted stand-in for motor-imagery
desynchronisation), in noise. Then MOABB's ``FakeDataset`` (generated, not
downloaded; it carries no signal) through braindecode's ``MOABBDataset`` and
``create_windows_from_events``.

Measured at the default size (78 s on 2 busy CPU cores, 1 torch thread):
trial accuracy 100 %, window accuracy 95.9 %, linear probe on the Stage 1
features 98.8 % on 80 test trials (chance 50 %; the planted rhythm is strong).
"""

# %%
# Settings
# --------
# ``SKEEGVID_EXAMPLE_SIZE``: ``tiny``, ``default`` or ``full``.
import os
import time
import warnings

import mne
import numpy as np
import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
SIZES = {
    "tiny": dict(n_trials=40, epochs=1),
    "default": dict(n_trials=160, epochs=15),
    "full": dict(n_trials=480, epochs=60),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
mne.set_log_level("ERROR")
warnings.filterwarnings("ignore", category=UserWarning)
print(f"size {SIZE!r}: {size}")
start = time.perf_counter()
SFREQ, CHANS = 250.0, ["C3", "Cz", "C4"]


def simulate(n_trials, seed):
    """4-s trials in Volts; class 1 puts the 10 Hz rhythm on C4 instead of C3."""
    rng = np.random.default_rng(seed)
    y = rng.permutation(np.arange(n_trials) % 2)
    t = np.arange(int(4 * SFREQ)) / SFREQ
    X = rng.normal(scale=10e-6, size=(n_trials, len(CHANS), t.size))
    rhythm = 5e-6 * np.sin(2 * np.pi * 10 * t + rng.uniform(0, 2 * np.pi, (n_trials, 1)))
    X[y == 0, 0] += rhythm[y == 0]
    X[y == 1, 2] += rhythm[y == 1]
    return X.astype(np.float32), y


# %%
# Arrays -> a braindecode dataset
# -------------------------------
# 1-s windows back to back: each 4-s trial is four windows.
from braindecode.datasets import create_from_X_y


def to_dataset(X, y):
    return create_from_X_y(
        X,
        y,
        drop_last_window=True,
        sfreq=SFREQ,
        ch_names=CHANS,
        window_size_samples=int(SFREQ),
        window_stride_samples=int(SFREQ),
    )


X_train, y_train = simulate(size["n_trials"], seed=0)
X_test, y_test = simulate(size["n_trials"] // 2, seed=1)
ds_train, ds_test = to_dataset(X_train, y_train), to_dataset(X_test, y_test)
print(f"train: {len(ds_train)} windows of {len(ds_train.datasets)} trials; test: {len(ds_test)}")

# %%
# fit(ds): no y, no sfreq
# -----------------------
# The labels are the targets, 250 Hz and the channel names come from the
# dataset. The input scaling inside the estimator makes Volts fine.
from skeegvid import EEGVIDClassifier

clf = EEGVIDClassifier(
    "EEGNetv4", lr=1e-3, max_epochs=size["epochs"], patience=None, random_state=0, verbose=0
)
clf.fit(ds_train)
print(f"sfreq_ {clf.sfreq_} Hz, ch_names_ {clf.ch_names_}, window_size_ {clf.window_size_}")
print(f"predictions: {clf.predict(ds_test).shape[0]} (one per trial)")
print(f"trial accuracy {clf.score(ds_test):.1%}, window accuracy {clf.score_windows(ds_test):.1%}")
same = np.array_equal(clf.predict_proba(ds_test), clf.predict_proba(X_test))
print(f"same probabilities as the equivalent arrays: {same}")

# %%
# Stage 1 features: one row per trial
# -----------------------------------
# :class:`~skeegvid.TLPPretrainer` takes the dataset too; its ``transform``
# gives one feature vector per trial, for any scikit-learn classifier.
from sklearn.linear_model import LogisticRegression

from skeegvid import TLPPretrainer

pre = TLPPretrainer(
    "EEGNetv4",
    latent_dim=32,
    lr=1e-3,
    max_epochs=size["epochs"],
    patience=None,
    random_state=0,
    verbose=0,
).fit(ds_train)
features = pre.transform(ds_test)
print(f"TLPPretrainer.transform(ds_test): {features.shape} (trials x 3 * latent_dim)")
probe = LogisticRegression(max_iter=1000).fit(pre.transform(ds_train), y_train)
print(f"linear probe on Stage 1 features: {probe.score(features, y_test):.1%}")

# %%
# Recordings -> windows from events
# ---------------------------------
# braindecode's ``MOABBDataset`` on MOABB's ``FakeDataset`` (generated
# offline), cut by ``create_windows_from_events`` into back-to-back 1-s
# windows; the EEG channels are picked first (the raw also holds a stim
# channel). FakeDataset is noise, so the scores mean nothing: this shows the
# path, trials rebuilt from ``i_trial_in_dataset`` and ``i_window_in_trial``.
import tempfile

from braindecode.datasets import MOABBDataset
from braindecode.preprocessing import Preprocessor, create_windows_from_events, preprocess

folder = tempfile.mkdtemp(prefix="skeegvid-bd-")
for var in ("MNE_DATA", "MOABB_RESULTS"):
    os.environ.setdefault(var, folder)
raw = MOABBDataset(
    "FakeDataset",
    subject_ids=[1],
    dataset_kwargs=dict(
        event_list=("left_hand", "right_hand"),
        n_sessions=2,
        n_runs=1,
        n_subjects=1,
        n_events=20,
        sfreq=128,
        channels=("C3", "Cz", "C4"),
        seed=0,
    ),
)
preprocess(raw, [Preprocessor("pick_types", eeg=True)])
windows = create_windows_from_events(
    raw, window_size_samples=128, window_stride_samples=128, drop_last_window=True
)
split = windows.split("session")
fake_clf = EEGVIDClassifier(
    "EEGNetv4", max_epochs=size["epochs"], patience=None, random_state=0, verbose=0
)
fake_clf.fit(split["0"])
n_trials = split["1"].get_metadata()["i_trial_in_dataset"].nunique()
print(
    f"FakeDataset: {len(split['1'])} windows -> {len(fake_clf.predict(split['1']))} trial "
    f"predictions ({n_trials} trials), sfreq_ {fake_clf.sfreq_} Hz"
)
import shutil

shutil.rmtree(folder, ignore_errors=True)
print(f"total time: {time.perf_counter() - start:.0f} s")
