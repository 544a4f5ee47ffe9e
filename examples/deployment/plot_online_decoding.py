"""
Online decoding: a recording played through the decoder
=======================================================

:mod:`skeegvid.online` decodes a live EEG stream window by window: one
decision per 1-s window a few milliseconds after its last sample, with the
study's preprocessing run causally (its state carried from chunk to chunk)
and each new window encoded once. Here a recording stands in for the device:
:func:`skeegvid.online.replay` plays it through the same
:class:`~skeegvid.online.OnlineDecoder` a live stream would go through.

The model is trained as it is deployed: ``make_preprocessing(sfreq,
causal=True)`` runs, on each training trial, exactly the causal chain the
decoder runs on the stream (hold-last repair, clipping on the previous block,
a causal band-pass from a steady state at the first sample, a trailing
boxcar), so the network sees online the kind of signal it was trained on. The
default, zero-phase pipeline (``sosfiltfilt``) is for offline work only: its
filters look at the future, which a stream does not have, and a model trained
behind it loses accuracy online (``OnlineDecoder`` warns about it).

The recording is made of simulated test trials laid end to end with
:func:`skeegvid.online.trials_to_raw` (one annotation per trial: the markers).
With ``realtime=False`` it is pushed in-process, 10 samples at a time, as fast
as the decoder goes (the same code path minus the LSL transport);
``realtime=True`` plays it through :class:`mne_lsl.player.PlayerLSL` on
localhost at its own pace (the ``full`` size does that). Needs the ``online``
extra: ``pip install "skeegvid[online]"`` (mne-lsl, which ships liblsl). For
a device, ``OnlineDecoder(model, "StreamName")``; see :doc:`/online`.
"""

# %%
# Settings, data and a fitted model
# ---------------------------------
import os

import matplotlib.pyplot as plt
import numpy as np
import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
SIZES = {
    "tiny": dict(n_trials_per_day=16, max_epochs=2, realtime=False),
    "default": dict(n_trials_per_day=48, max_epochs=20, realtime=False),
    "full": dict(n_trials_per_day=96, max_epochs=60, realtime=True),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
print(f"size {SIZE!r}: {size}")

from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing
from skeegvid.datasets import VIG48_CHANNELS, simulate_vig48

sim = simulate_vig48(
    n_days=3,
    n_trials_per_day=size["n_trials_per_day"],
    grid_shape=(2, 2),
    fixed_duration=4.0,
    random_state=0,
)
train, test = sim.day < 2, sim.day == 2
X_train, y_train, X_test, y_test = sim.X[train], sim.y[train], sim.X[test], sim.y[test]
# causal=True: train on the chain the decoder runs online (train as deployed)
model = make_pipeline(
    make_preprocessing(sim.sfreq, causal=True),
    EEGVIDClassifier(
        "EEGNetv4",
        sfreq=sim.sfreq,
        lr=1e-3,
        max_epochs=size["max_epochs"],
        patience=None,
        random_state=0,
        verbose=0,
    ),
)
model.fit(X_train, y_train)
print(
    "offline (the causal preprocessing on each test trial): window accuracy "
    f"{model.score_windows(X_test, y_test):.1%}, trial accuracy {model.score(X_test, y_test):.1%}"
)

# %%
# The recording
# -------------
# Test trials end to end, 1 s of silence between them, one annotation per
# trial whose description is its label.
from skeegvid.online import replay, trials_to_raw

raw = trials_to_raw(X_test, y_test, sim.sfreq, ch_names=VIG48_CHANNELS)
print(raw)

# %%
# Replay
# ------
# ``align="markers"`` cuts windows from each marker's onset, gives each trial
# its own history (left-padded at its start, as offline) and makes a trial
# decision after ``trial_windows`` windows. The callback sees every decision
# as it is made.
shown = []


def show_first(decision):
    if len(shown) < 6:
        shown.append(decision)
        latency = getattr(decision, "latency", None)  # window decisions only
        print(
            f"{decision.kind:>6} decision, trial {decision.segment}: {decision.label} "
            f"(true {decision.true_label})"
            + ("" if latency is None else f", {1e3 * latency:.1f} ms after its last sample")
        )


result = replay(
    model,
    raw,
    realtime=size["realtime"],
    align="markers",
    trial_windows=4,
    callback=show_first,
)
summary = result.summary()
print(
    f"online (causal): window accuracy {result.window_accuracy:.1%}, trial accuracy "
    f"{result.trial_accuracy:.1%} over {summary['n_windows']} windows"
)
print(
    f"latency median {result.latency['median_ms']:.1f} ms, p95 {result.latency['p95_ms']:.1f} ms;"
    f" {result.realtime_factor:.0f} x real time"
)

# %%
# Online equals offline, with the same filter
# -------------------------------------------
# Online, the filters run over the whole recording, so a trial starts from
# the state the previous trial and the silence left, where the offline score
# above filtered each trial from a fresh state: that, not the streaming, is
# the difference between the two accuracies (at the default size, 93.2 %
# offline and 88.0 % online per window, 93.8 % both per trial).
# :func:`~skeegvid.online.offline_reference` decodes the same windows in one
# batch with the same causal filter over the same recording, and the
# probabilities agree to float32 rounding.
from skeegvid.online import offline_reference

online = np.array([d.proba for d in result.windows])
offline = offline_reference(result.decoder, result.windows)
print(f"max |online - offline, same causal filter| = {np.abs(online - offline).max():.1e}")

# %%
# The decisions over time: the posterior of the true class per window, and
# each window's decision latency.
t = np.array([d.t_end for d in result.windows])
true = np.array([list(model.classes_).index(d.true_label) for d in result.windows])
fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True, layout="constrained")
ax1.plot(t, online[np.arange(len(true)), true], ".")
ax1.axhline(0.25, color="k", ls="--", label="chance")
ax1.set_ylabel("p(true class)")
ax1.legend(loc="upper right")
ax2.plot(t, [1e3 * d.latency for d in result.windows], ".")
ax2.set_ylabel("latency (ms)")
ax2.set_xlabel("stream time (s)")
plt.show()
