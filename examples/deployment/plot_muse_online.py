"""
Online decoding of a Muse headband: left or right visual field
==============================================================

Real EEG from a consumer headband, decoded stimulus by stimulus the way a
live application would: a held-out recording is replayed through
:class:`~skeegvid.online.OnlineDecoder`, which publishes every decision as an
LSL stream (``outlet=``), and an inlet in this script reads them back, as a
speller or a game would.

**Data.** Muse 2016 recordings (TP9, AF7, AF8, TP10 at 256 Hz, in µV) made
with muse-lsl for NeuroTechX eeg-notebooks (v0.1, BSD-3-Clause; credit
Barachant, Morrison, Banville et al.), read by
:func:`skeegvid.datasets.read_muse_csv` from
``$SKEEGVID_DATA/muse_eeg_notebooks`` (default ``../shared/data`` next to the
checkout). In the *left-right* paradigm a grating is flashed for 200 ms in the
left or the right visual field, one every 0.45 s or so (250 ± 50 ms between
flashes), about 260 per 2-min recording. This is a **visual** paradigm, not
motor imagery: the classes differ in the visual evoked response to each
flash, seen through four forehead and behind-the-ear electrodes. skeegvid
downloads nothing; without the files this example says where it looked and
stops.

**Protocol.** Subject 1's five recordings: the first four train the model,
the fifth is held out and replayed. A decision is made on the 0.375 s
(96 samples) from each flash's onset, which ends before the next flash
starts; each flash is one trial of one window, so its trial decision is its
window decision. EEGNet (``EEGVIDClassifier("EEGNetv4", pretrain=False)``)
is trained behind the causal preprocessing, as it is deployed.

**Measured** at the default size (2 CPU cores, one torch thread, 30 epochs):
held-out window accuracy 72.0 % online, equal to the offline accuracy of the
same causal chain (chance 50 %; the majority class of the held-out recording
is 52.9 %), every decision read back from the outlet. One subject, one
held-out recording, one seed: an illustration, not a benchmark.
"""

# %%
# Settings
# --------
# ``SKEEGVID_EXAMPLE_SIZE``: ``tiny`` (two training recordings, one epoch: a
# check that every step runs), ``default``, or ``full`` (more epochs with
# early stopping; ``SKEEGVID_DEVICE=cuda`` for a GPU).
import os
import sys
import time
import uuid

import matplotlib.pyplot as plt
import numpy as np
import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
DEVICE = os.environ.get("SKEEGVID_DEVICE", "cpu")
SIZES = {
    "tiny": dict(n_train=2, max_epochs=1, patience=None),
    "default": dict(n_train=4, max_epochs=30, patience=None),
    "full": dict(n_train=4, max_epochs=200, patience=30),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
print(f"size {SIZE!r}: {size}")

# %%
# The recordings, if they are there
# ---------------------------------
# :func:`~skeegvid.datasets.read_muse_csv` gives an :class:`mne.io.RawArray`
# in V with one annotation per flash (marker 1: left, 2: right).
from skeegvid.config import data_dir

try:
    folder = data_dir(subfolder="muse_eeg_notebooks")
except FileNotFoundError as err:
    print(err)
    print("The Muse recordings are not on this machine: nothing to run, stopping.")
    sys.exit(0)

from skeegvid.datasets import read_muse_csv

MUSE_SFREQ = 256.0  # the Muse EEG rate

files = sorted((folder / "visual" / "left-right" / "subject1" / "session1").glob("*.csv"))
train_files, test_file = files[: size["n_train"]], files[-1]
raws = [read_muse_csv(f, mapping={1: "left", 2: "right"}) for f in [*train_files, test_file]]
print(f"Muse left-right, subject 1: {len(train_files)} recordings for training, 1 held out")

# %%
# Train as deployed
# -----------------
# ``make_preprocessing(sfreq, causal=True)`` is the chain the decoder runs on
# the stream: hold-last repair, clipping on the previous second, a causal
# band-pass (0.5-45 Hz) and a trailing boxcar, then the training mean and
# scale. Fitted on a 3-D array of trials it filters each trial from a fresh
# state, as at the start of a recording. Here a flash comes every 0.45 s, with
# no quiet time in between for the filters to settle, so the chain runs over
# each whole recording, from its first sample, exactly as it will online, and
# the training epochs are cut from its output.
from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing

WINDOW = 96  # 0.375 s: ends before the next flash (the shortest gap is 100 samples)


def epochs_at_flashes(filtered, raw):
    """The window after each flash, cut from a recording's causal output, and its label."""
    onsets = np.round(raw.annotations.onset * MUSE_SFREQ).astype(int)
    keep = onsets + WINDOW <= filtered.shape[1]
    X = np.stack([filtered[:, o : o + WINDOW] for o in onsets[keep]])
    y = np.array([str(d) for d in raw.annotations.description])[keep]
    return X, y


recordings = np.stack([raw.get_data() for raw in raws[:-1]])  # (n_recordings, 4, n_times)
pre = make_preprocessing(MUSE_SFREQ, causal=True).fit(recordings)
pairs = [epochs_at_flashes(z, raw) for z, raw in zip(pre.transform(recordings), raws[:-1])]
X_train = np.concatenate([X for X, _ in pairs])
y_train = np.concatenate([y for _, y in pairs])
clf = EEGVIDClassifier(
    "EEGNetv4",
    pretrain=False,
    sfreq=MUSE_SFREQ,
    window_size=WINDOW,
    lr=1e-3,
    max_epochs=size["max_epochs"],
    patience=size["patience"],
    device=DEVICE,
    random_state=0,
    verbose=0,
)
began = time.perf_counter()
clf.fit(X_train, y_train)
model = make_pipeline(pre, clf)  # both fitted: what a deployment saves and loads
print(f"trained on {len(y_train)} flashes in {time.perf_counter() - began:.0f} s")

# offline: the same chain over the held-out recording, every window in one batch
test_raw = raws[-1]
X_test, y_test = epochs_at_flashes(pre.transform(test_raw.get_data()[None])[0], test_raw)
offline_proba = clf.predict_proba(X_test)
offline_acc = float(np.mean(clf.classes_[offline_proba.argmax(axis=1)] == y_test))
majority = max(np.mean(y_test == c) for c in clf.classes_)
print(f"held-out recording: {len(y_test)} flashes; chance 50%, majority class {majority:.1%}")
print(f"offline (the same causal chain): window accuracy {offline_acc:.1%}")

# %%
# Replay the held-out recording, decisions out as LSL
# ---------------------------------------------------
# The decoder gets the raw recording in 12-sample chunks (muselsl's chunk
# size), as fast as it goes, and the flashes as markers (``align="markers"``:
# one window from each marker's onset, then that trial's decision).
# ``outlet=`` publishes every decision: class probabilities, the label's
# index, window (0) or trial (1), the trial number, stamped with the stream
# timestamp of the window's last sample. The inlet connects before the first
# sample is pushed, so it misses none.
from mne_lsl.lsl import StreamInlet, resolve_streams

from skeegvid.online import OnlineDecoder

name = f"skeegvid-muse-decisions-{uuid.uuid4().hex[:6]}"
decoder = OnlineDecoder(model, sfreq=MUSE_SFREQ, align="markers", trial_windows=1, outlet=name)
inlet = StreamInlet(resolve_streams(timeout=10, name=name)[0])
inlet.open_stream(timeout=10)
assert decoder.decision_outlet.wait_for_consumers(10), "the inlet did not connect"
print(f"outlet {name!r}: channels {inlet.get_sinfo().get_channel_names()}")

for description, onset in zip(test_raw.annotations.description, test_raw.annotations.onset):
    decoder.add_marker(description, float(onset))
data = test_raw.get_data()
began = time.perf_counter()
for start in range(0, data.shape[1], 12):
    decoder.push(data[:, start : start + 12])
decoder.flush()
wall = time.perf_counter() - began

rows, stamps = [], []
deadline = time.time() + 10
while len(rows) < decoder.decision_outlet.n_pushed_ and time.time() < deadline:
    chunk, ts = inlet.pull_chunk(timeout=0.5)
    rows += list(chunk)
    stamps += list(ts)
rows = np.asarray(rows)
# liblsl 1.17 logs "Stream transmission broke off" when an inlet closes in the
# process of its outlet: harmless here, every decision has arrived
inlet.close_stream()
decoder.close()
assert len(rows) == len(decoder.history), "decisions lost on the way"
print(f"decisions read back from the outlet: {len(rows)} of {decoder.decision_outlet.n_pushed_}")

# %%
# Online accuracy, from what the reader received
# ----------------------------------------------
# Column ``label`` is the index of the decided class in ``classes_`` (-1 for
# a decision made on corrupt data: none here); the true labels are the
# markers'. Trained as deployed, the online decisions are the offline ones.
classes = list(clf.classes_)
k = len(classes)
truth = np.array([classes.index(d.true_label) for d in decoder.history])
is_trial = rows[:, k + 1] == 1
hits = rows[:, k] == truth
window_acc, trial_acc = hits[~is_trial].mean(), hits[is_trial].mean()
online_proba = rows[~is_trial, :k]
latency = decoder.latency_summary()["latency"]
print(
    f"online: window accuracy {window_acc:.1%}, trial accuracy {trial_acc:.1%} over "
    f"{int(is_trial.sum())} trials (chance 50%, majority class {majority:.1%})"
)
print(f"max |online - offline probability| = {np.abs(online_proba - offline_proba).max():.1e}")
print(
    f"latency median {latency['median_ms']:.1f} ms, p95 {latency['p95_ms']:.1f} ms; "
    f"{data.shape[1] / MUSE_SFREQ / wall:.0f} x real time"
)

# %%
# The decisions over the held-out recording: the probability of "right" per
# flash, by the flash's true side.
t = np.asarray(stamps)[~is_trial]
p_right = online_proba[:, classes.index("right")]
right = truth[~is_trial] == classes.index("right")
fig, ax = plt.subplots(figsize=(8, 3), layout="constrained")
ax.plot(t[right], p_right[right], ".", label="right-field flash")
ax.plot(t[~right], p_right[~right], ".", label="left-field flash")
ax.axhline(0.5, color="k", ls="--")
ax.set_xlabel("stream time (s)")
ax.set_ylabel('p("right")')
ax.legend(loc="upper right")
plt.show()
