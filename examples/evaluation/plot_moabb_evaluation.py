"""
MOABB evaluation
================

skeegvid's estimators are scikit-learn estimators, so MOABB's evaluations run
them as they are. Here MOABB's
:class:`~moabb.evaluations.CrossSessionEvaluation` (train on one recording
day, test on the other, per subject) runs four pipelines on
:class:`skeegvid.datasets.SimulatedVIG48Dataset`, the VIG-48 simulator served
as a MOABB dataset (nothing is downloaded; unlike MOABB's ``FakeDataset`` it
has a signal to find): 2 subjects, 2 days of 96 cues of 4 s, a 2 x 4 grid
(8 classes, chance 12.5 %).

* ``TS+LR 8-30Hz``: the classical motor-imagery anchor
  (:func:`skeegvid.evaluation.make_ts_lr`: 8-30 Hz band-pass, covariances,
  tangent space, logistic regression). The planted gaze signal is a slow EOG
  step whose *sign* encodes the column, and covariances drop signs: a reminder
  that a classical pipeline has to fit the signal;
* ``window-shape+LR``: a classical pipeline that does fit it (skeegvid's
  preprocessing, each channel's mean 1-s window shape, a logistic regression);
* ``EEGNet`` and ``TLP-EEGNet``: ``EEGVIDClassifier("EEGNetv4")`` without and
  with Stage 1.

MOABB hands skeegvid arrays in microvolts; the estimators' input scaling makes
the unit irrelevant. For real data, ``skeegvid.datasets.BCIIV2bLocal`` serves
the local BCI IV-2b export to MOABB the same way.

Measured at the default size (109 s on 2 busy CPU cores, 1 torch thread),
mean accuracy over 2 subjects x 2 folds: TS+LR 23.7 %, window-shape+LR
51.8 %, EEGNet 64.1 %, TLP-EEGNet 70.6 % (chance 12.5 %): one seed and 4
folds of 96 test cues, about 5 points of sampling error each.
"""

# %%
# Settings, and MOABB's folders
# -----------------------------
# MOABB and MNE write their results and configuration into folders that
# default to the home directory; a temporary folder keeps them out of it.
# ``SKEEGVID_EXAMPLE_SIZE``: ``tiny``, ``default`` or ``full`` (5 subjects,
# 3 days of 192 cues, 60 + 100 epochs; meant for a GPU).
import os
import shutil
import tempfile
import time

import numpy as np
import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
DEVICE = os.environ.get("SKEEGVID_DEVICE", "cpu")
SIZES = {
    "tiny": dict(n_subjects=1, n_days=2, n_trials_per_day=24, stage1_epochs=1, stage2_epochs=2),
    "default": dict(
        n_subjects=2, n_days=2, n_trials_per_day=96, stage1_epochs=15, stage2_epochs=20
    ),
    "full": dict(n_subjects=5, n_days=3, n_trials_per_day=192, stage1_epochs=60, stage2_epochs=100),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
start = time.perf_counter()
folder = tempfile.mkdtemp(prefix="skeegvid-moabb-")
for var in ("MNE_DATA", "MOABB_RESULTS"):
    os.environ.setdefault(var, os.path.join(folder, var.lower()))
    os.makedirs(os.environ[var], exist_ok=True)
GRID, SFREQ = (2, 4), 256.0  # SimulatedVIG48Dataset's sampling rate

# %%
# The pipelines
# -------------
# The simulated gaze steps are locked to the 1-s windows, so the mean window
# shape of a trial carries its cell: ``window_shape`` is the classical
# pipeline's feature.
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer, StandardScaler

from skeegvid import EEGVIDClassifier, TLPPretrainer, make_preprocessing
from skeegvid.evaluation import make_ts_lr


def window_shape(X, window_size=256, n_bins=16):
    """Per channel, the mean over a trial's 1-s windows of the window binned in time."""
    X = np.asarray(X)
    n_windows = X.shape[-1] // window_size
    X = X[..., : n_windows * window_size]
    X = X.reshape(len(X), X.shape[1], n_windows, n_bins, window_size // n_bins)
    return X.mean(axis=(2, 4)).reshape(len(X), -1)


stage1 = TLPPretrainer(
    "EEGNetv4",
    sfreq=SFREQ,
    latent_dim=32,
    lr=1e-3,
    max_epochs=size["stage1_epochs"],
    patience=None,
    device=DEVICE,
    random_state=0,
    verbose=0,
)
stage2 = dict(
    sfreq=SFREQ,
    lr=1e-3,
    max_epochs=size["stage2_epochs"],
    patience=None,
    device=DEVICE,
    random_state=0,
    verbose=0,
)
pipelines = {
    "TS+LR 8-30Hz": make_ts_lr(SFREQ),
    "window-shape+LR": make_pipeline(
        make_preprocessing(SFREQ),
        FunctionTransformer(window_shape, kw_args=dict(window_size=int(SFREQ))),
        StandardScaler(),
        LogisticRegression(C=0.1, max_iter=2000),
    ),
    "EEGNet": make_pipeline(
        make_preprocessing(SFREQ), EEGVIDClassifier("EEGNetv4", pretrain=False, **stage2)
    ),
    "TLP-EEGNet": make_pipeline(
        make_preprocessing(SFREQ), EEGVIDClassifier("EEGNetv4", pretrain=stage1, **stage2)
    ),
}

# %%
# The evaluation
# --------------
# :func:`skeegvid.datasets.make_moabb_paradigm` gives the dataset's paradigm
# without MOABB's own band-pass (skeegvid's preprocessing filters).
from moabb.evaluations import CrossSessionEvaluation

from skeegvid.datasets import SimulatedVIG48Dataset, make_moabb_paradigm

dataset = SimulatedVIG48Dataset(
    n_subjects=size["n_subjects"],
    n_days=size["n_days"],
    n_trials_per_day=size["n_trials_per_day"],
    grid_shape=GRID,
    signal_strength=1.0,
    trial_duration=4.0,
    random_state=0,
)
evaluation = CrossSessionEvaluation(
    paradigm=make_moabb_paradigm(dataset),
    datasets=[dataset],
    hdf5_path=os.path.join(folder, "results"),
    overwrite=True,
)
results = evaluation.process(pipelines)
print(f"MOABB CrossSessionEvaluation on {dataset.code}; size {SIZE!r}")
print(f"score: accuracy on the held-out day; chance {1 / 8:.1%}")

# %%
# The scores
# ----------
# MOABB returns one row per subject, held-out session and pipeline.
chance = 1 / (GRID[0] * GRID[1])
per_subject = results.groupby(["pipeline", "subject"])["score"].mean().unstack("subject")
fit_time = results.groupby("pipeline")["time"].sum()
subjects = list(per_subject.columns)
header = f"{'pipeline':<16}" + "".join(f"{'subj ' + str(s):>9}" for s in subjects)
print(header + f"{'mean':>9}{'fit time':>10}")
for name in pipelines:
    row = per_subject.loc[name]
    cells = "".join(f"{row[s]:>9.1%}" for s in subjects)
    print(f"{name:<16}{cells}{row.mean():>9.1%}{fit_time[name]:>9.0f}s")
print(f"{'chance':<16}" + "".join(f"{chance:>9.1%}" for _ in subjects) + f"{chance:>9.1%}")
gap = {name: 100 * (per_subject.loc[name].mean() - chance) for name in pipelines}
print(
    f"Reading: above chance by {gap['TS+LR 8-30Hz']:+.0f} pts for TS+LR, "
    f"{gap['window-shape+LR']:+.0f} for the window-shape pipeline, {gap['EEGNet']:+.0f} "
    f"for EEGNet and {gap['TLP-EEGNet']:+.0f} for TLP-EEGNet."
)
shutil.rmtree(folder, ignore_errors=True)
print(f"total time: {time.perf_counter() - start:.0f} s")
