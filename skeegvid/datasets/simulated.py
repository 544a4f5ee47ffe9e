"""Planted-signal simulator of the VIG-48 visual-intention task (method §1, §11).

The study's VIG-48 recordings are not public, so skeegvid ships a simulator
with the same shape: a 4-channel Muse montage (AF7, AF8, TP9, TP10) at
256 Hz, cues of 3–6 s during which the user looks at one cell of a 6 x 8
grid, several recording days. The label-carrying signal is ocular (EOG), as
it is for gaze-directed intention on frontal electrodes:

* horizontal gaze moves AF7 and AF8 in opposite directions (corneo-retinal
  dipole), proportionally to the column offset from the grid centre;
* vertical gaze moves both frontal electrodes the same way, proportionally
  to the row offset (row 0 is the top row and gives a positive deflection);
* the cued cell pulses once per second from the cue onset and every pulse
  draws an orienting saccade out to the cell (latency 150–300 ms for the
  first, then the day's latency ± 30 ms), a hold of the day's hold time
  ± 50 ms with a slow drift back, and a return saccade part of the way to
  the centre. Every 1-s window therefore holds one out-and-back step pair,
  time-locked to the window, whose signs and sizes encode the column and
  the row: the steps survive the study's 0.5–45 Hz band-pass and robust
  clipping (method §3), the sustained offset of the cue does not;
* covert attention lateralises alpha on TP9/TP10: alpha grows over the side
  of the cued column and shrinks over the other (a power cue, invisible to
  window means).

``signal_strength`` scales the EOG gain, the depth of the return saccade
(0.6 x strength of the eccentricity, at most 0.9) and the alpha
lateralisation (0.3 x strength, at most 0.6), so the band-passed gaze
signal grows like strength² up to 1.5 and linearly after.

Everything else is nuisance: blinks (large, same polarity on AF7/AF8), alpha
bursts (≈10 Hz, stronger on TP9/TP10), pink background noise and slow drift,
and per-day changes (channel gains, DC offsets, noise level, drift level,
blink rate, alpha frequency, saccade latency and hold time, and a small
gaze-calibration shift, rotation and gain), which make cross-day decoding
harder than within-day decoding.

Measured levels (seed 0, 3 days x 96 cues, 6 x 8 grid, ``make_preprocessing(256.0)``
fitted on days 0–1, each 1-s window averaged into 16 bins per channel,
``StandardScaler`` + ``LogisticRegression(C=0.1)`` trained on days 0–1 and
tested on day 2; chance 2.1 %): window Top-1 3.3 % at strength 0, 4.8 % at
0.5, 11 % at 1, 15 % at 2 and 16 % at 3 (without the preprocessing: 2.8,
4.6, 5.6, 8.9 and 12 %). At equal training size (144 cues, 3 per cell,
tested on day 2) the same model reaches 19 % when the training cues include
day 2 and 14 % when they do not (strength 3). On a 2 x 4 grid (144 cues a
day, 96 for training) it reaches 72 % within day vs 64 % across days
(strength 1, mean of seeds 0–2; chance 12.5 %). These are the checks of
``tests/test_datasets.py``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.fft import irfft, next_fast_len, rfft, rfftfreq
from scipy.ndimage import uniform_filter1d
from sklearn.utils import Bunch, check_random_state

from ..validation import check_grid_shape as _check_grid
from ..validation import check_sfreq

__all__ = ["VIG48_CHANNELS", "simulate_vig48"]

#: Channel order of the simulator (and of the study's Muse montage).
VIG48_CHANNELS = ("AF7", "AF8", "TP9", "TP10")

# Amplitudes in Volts at ``signal_strength=1``.
_EOG_H = 28e-6  # horizontal EOG at the outermost column
_EOG_V = 21e-6  # vertical EOG at the outermost row
# How much of the frontal EOG reaches the mastoid electrodes (same side sign).
_TP_COUPLING = 0.15
# Cue-locked re-orienting (see the module docstring): the cued cell pulses every
# ``_PULSE_PERIOD`` s; each pulse draws a saccade out to the cell, the gaze drifts back
# by ``_HOLD_DRIFT`` of its eccentricity per second while on the cell, and a return
# saccade gives up ``_RETURN * signal_strength`` of it (at most ``_MAX_RETURN``).
_PULSE_PERIOD = 1.0
_HOLD_DRIFT = 0.3
_RETURN = 0.6
_MAX_RETURN = 0.9
# Alpha lateralisation: relative change of TP9/TP10 alpha amplitude per unit of
# horizontal eccentricity at ``signal_strength=1`` (at most ``_MAX_ALPHA_LAT``).
_ALPHA_LAT = 0.3
_MAX_ALPHA_LAT = 0.6
# Mixing of horizontal/vertical gaze into (AF7, AF8, TP9, TP10).
_H_MIX = np.array([-1.0, 1.0, -_TP_COUPLING, _TP_COUPLING])
_V_MIX = np.array([1.0, 1.0, 0.05, 0.05])
_BLINK_MIX = np.array([1.0, 0.95, 0.08, 0.08])
_ALPHA_MIX = np.array([0.35, 0.35, 1.0, 1.0])


def _pink_noise(rng: np.random.Generator, n_chans: int, n_samples: int) -> np.ndarray:
    """Unit-variance noise with a 1/f power spectrum (per channel)."""
    n_fft = next_fast_len(n_samples, real=True)  # odd lengths make the FFT slow
    spec = rfft(rng.standard_normal((n_chans, n_fft)), axis=1)
    freqs = rfftfreq(n_fft)
    scale = np.zeros_like(freqs)
    scale[1:] = 1.0 / np.sqrt(freqs[1:] * n_fft)  # 1/f power, no DC
    pink = irfft(spec * scale, n=n_fft, axis=1)[:, :n_samples]
    return pink / pink.std(axis=1, keepdims=True)


def _lowpass_noise(
    rng: np.random.Generator, n_chans: int, n_samples: int, sfreq: float, fmax: float
) -> np.ndarray:
    """Unit-variance noise band-limited to ``(0, fmax]`` Hz (drifts, envelopes)."""
    n_fft = next_fast_len(n_samples, real=True)
    spec = rfft(rng.standard_normal((n_chans, n_fft)), axis=1)
    freqs = rfftfreq(n_fft, d=1.0 / sfreq)
    spec[:, (freqs > fmax) | (freqs == 0)] = 0.0
    out = irfft(spec, n=n_fft, axis=1)[:, :n_samples]
    return out / (out.std(axis=1, keepdims=True) + 1e-30)


def _day_recording(
    rng: np.random.Generator,
    labels: np.ndarray,
    durations: np.ndarray,
    grid_shape: tuple[int, int],
    sfreq: float,
    signal_strength: float,
) -> tuple[np.ndarray, np.ndarray]:
    """One continuous day: returns data (4, n_samples) in V and cue onsets."""
    n_rows, n_cols = grid_shape
    n_chans = len(VIG48_CHANNELS)
    # Day-specific nuisance parameters.
    gain = np.exp(rng.normal(0.0, 0.15, n_chans))
    dc_offset = rng.normal(0.0, 30e-6, n_chans)
    noise_level = rng.uniform(0.8, 1.25)
    drift_level = rng.uniform(0.5, 1.5)
    blink_rate = rng.uniform(0.15, 0.35)  # per second
    alpha_freq = rng.normal(10.0, 0.5)
    # Gaze geometry of the day: the user sits a little off-centre (calibration
    # shift), the headband sits a little rotated (h/v mixing) and the frontal
    # contacts pick up more or less EOG. These scale with the signal, so they
    # keep cross-day decoding harder than within-day decoding at any strength.
    calib = rng.normal(0.0, 0.1, 2)
    # The user's rhythm of the day: saccade latency and time spent on the cell.
    latency = rng.uniform(0.08, 0.25)
    hold_time = rng.uniform(0.3, 0.6)
    angle = rng.normal(0.0, 0.1)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    rot = rot * np.exp(rng.normal(0.0, 0.1, 2))[:, None]

    iti = rng.uniform(1.0, 2.0, len(labels))
    lead = int(round(1.0 * sfreq))
    onsets = np.empty(len(labels), dtype=np.int64)
    t = lead
    for i, (dur, gap) in enumerate(zip(durations, iti, strict=True)):
        onsets[i] = t
        t += int(dur) + int(round(gap * sfreq))
    n_samples = t + lead

    # Gaze trace in normalised units: -1..1 from the left/bottom to the
    # right/top edge of the grid; 0 is the fixation cross between cues.
    gaze = np.zeros((2, n_samples))
    attended = np.zeros(n_samples)  # horizontal offset of the cued cell, 0 between cues
    half_w, half_h = max((n_cols - 1) / 2, 0.5), max((n_rows - 1) / 2, 0.5)  # 1-cell axes
    period = max(int(round(_PULSE_PERIOD * sfreq)), 2)
    depth = min(_RETURN * signal_strength, _MAX_RETURN)  # engagement grows with strength
    for label, onset, dur in zip(labels, onsets, durations, strict=True):
        row, col = divmod(int(label), n_cols)
        h = (col - (n_cols - 1) / 2) / half_w
        v = -(row - (n_rows - 1) / 2) / half_h
        target = np.array([h, v]) + calib + rng.normal(0.0, 0.06, 2)  # pointing error
        stop = onset + int(dur)
        attended[onset:stop] = h
        # The cued cell pulses once per period from the cue onset; each pulse draws an
        # orienting saccade out to the cell (latency 150-300 ms for the first, then the
        # day's latency), a hold with drift back, then a return saccade part of the way
        # toward the centre. Every 1-s window therefore holds one
        # out-and-back step pair whose signs and sizes encode the cell.
        lat = np.r_[
            rng.uniform(0.15, 0.3), latency + rng.uniform(-0.03, 0.03, (int(dur) - 1) // period)
        ]
        outs = onset + np.arange(len(lat)) * period + np.round(lat * sfreq).astype(np.int64)
        outs = outs[outs < stop]
        ends = np.r_[outs[1:], stop]
        for out, end in zip(outs, ends, strict=True):
            landing = target + rng.normal(0.0, 0.03, 2)  # fixation jitter
            seg = np.arange(end - out) / sfreq
            hold = hold_time + rng.uniform(-0.05, 0.05)  # s on the cell before the return saccade
            level = np.where(seg < hold, 1.0 - _HOLD_DRIFT * seg, 1.0 - depth)
            gaze[:, out:end] = landing[:, None] * level[None, :]
    gaze += rng.normal(0.0, 0.01, (2, 1)) + 0.005 * _lowpass_noise(rng, 2, n_samples, sfreq, 2.0)
    # ~30 ms saccades: a short moving average turns the steps into ramps.
    gaze = uniform_filter1d(gaze, size=max(int(round(0.03 * sfreq)), 1), axis=1, mode="nearest")
    gaze = rot @ gaze
    eog = signal_strength * (
        _EOG_H * _H_MIX[:, None] * gaze[0][None, :] + _EOG_V * _V_MIX[:, None] * gaze[1][None, :]
    )

    # Blinks: raised-cosine bumps of 200–400 ms, 60–150 µV on the frontal pair.
    blinks = np.zeros(n_samples)
    n_blinks = rng.poisson(blink_rate * n_samples / sfreq)
    for b_onset in rng.integers(0, n_samples, n_blinks):
        width = int(round(rng.uniform(0.2, 0.4) * sfreq))
        shape = np.sin(np.pi * np.arange(width) / width) ** 2 * rng.uniform(60e-6, 150e-6)
        end = min(b_onset + width, n_samples)
        blinks[b_onset:end] += shape[: end - b_onset]
    blink_part = _BLINK_MIX[:, None] * blinks[None, :]

    # Alpha bursts: a 10 Hz carrier with a slow random envelope.
    times = np.arange(n_samples) / sfreq
    envelope = np.abs(_lowpass_noise(rng, 1, n_samples, sfreq, 0.5))[0]
    phase = rng.uniform(0, 2 * np.pi) + rng.normal(0.0, 0.3, n_chans)
    carrier = np.sin(2 * np.pi * alpha_freq * times[None, :] + phase[:, None])
    # Covert attention to one side raises alpha over the same side and lowers it over
    # the other (TP9 is left): a power cue to the column, invisible to window means.
    lat = np.clip(_ALPHA_LAT * signal_strength * attended, -_MAX_ALPHA_LAT, _MAX_ALPHA_LAT)
    lateral = np.ones((n_chans, n_samples))
    lateral[2] -= lat
    lateral[3] += lat
    alpha = 6e-6 * _ALPHA_MIX[:, None] * lateral * envelope[None, :] * carrier

    # Background: pink noise (partly common to all channels) and slow drift.
    pink = 0.8 * _pink_noise(rng, n_chans, n_samples) + 0.6 * _pink_noise(rng, 1, n_samples)
    background = 8e-6 * noise_level * pink
    drift = (
        6e-6
        * drift_level
        * (
            0.7 * _lowpass_noise(rng, n_chans, n_samples, sfreq, 0.05)
            + 0.7 * _lowpass_noise(rng, 1, n_samples, sfreq, 0.05)
        )
    )

    data = gain[:, None] * (eog + blink_part + alpha + background + drift) + dc_offset[:, None]
    return data, onsets


def simulate_vig48(
    n_days: int = 3,
    n_trials_per_day: int = 96,
    grid_shape: tuple[int, int] = (6, 8),
    sfreq: float = 256.0,
    cue_duration: tuple[float, float] = (3.0, 6.0),
    signal_strength: float = 1.0,
    fixed_duration: float | None = None,
    random_state=0,
    return_continuous: bool = False,
) -> Bunch:
    """Simulate VIG-48 recordings with a planted gaze signal.

    Parameters
    ----------
    n_days : int, default=3
        Recording days (sessions); each has its own nuisance parameters.
    n_trials_per_day : int, default=96
        Cues per day. Labels are balanced inside a day: every cell appears
        ``n_trials_per_day // n_cells`` or one more time, in random order.
    grid_shape : (int, int), default=(6, 8)
        ``(N, M)`` grid; label ``i`` is the cell at row ``i // M``, column ``i % M``.
    sfreq : float, default=256.0
        Sampling rate in Hz.
    cue_duration : (float, float), default=(3.0, 6.0)
        Cue lengths are drawn uniformly (continuous, not whole seconds) from
        this range in seconds and rounded to whole samples, so a cue holds
        3 to 5 whole 1-s windows plus a remainder.
    signal_strength : float, default=1.0
        Scale of the label-carrying signal: the gaze-related EOG gain, the
        depth of the cue-locked return saccades and the alpha lateralisation
        (see the module docstring for the measured decoding levels); 0 gives
        pure nuisance.
    fixed_duration : float, optional
        If given, every cue lasts this many seconds and ``X`` is a 3-D array.
    random_state : int, RandomState instance or None, default=0
        Seed; the output is identical for identical seeds.
    return_continuous : bool, default=False
        Also return the continuous recording of each day.

    Returns
    -------
    Bunch
        ``X``: list of arrays ``(4, n_times_i)`` one per cue (ragged), or an
        array ``(n_trials, 4, n_times)`` when ``fixed_duration`` is given; in V.
        ``y``: int cell labels. ``day``: int day of each trial. ``sfreq``,
        ``ch_names`` (AF7, AF8, TP9, TP10), ``grid_shape``. With
        ``return_continuous=True``, ``continuous``: one dict per day with
        ``"data"`` (4, n_samples) and ``"events"``, a DataFrame with columns
        ``onset``, ``duration`` (samples) and ``label``.

    Examples
    --------
    >>> sim = simulate_vig48(n_days=2, n_trials_per_day=8, grid_shape=(2, 2),
    ...                      fixed_duration=3.0)
    >>> sim.X.shape, sorted(set(sim.y.tolist())), sim.day.tolist().count(1)
    ((16, 4, 768), [0, 1, 2, 3], 8)
    """
    n_rows, n_cols = _check_grid(grid_shape)
    n_cells = n_rows * n_cols
    if int(n_days) < 1 or int(n_trials_per_day) < 1:
        raise ValueError(
            f"n_days and n_trials_per_day must be positive, got {n_days} and {n_trials_per_day}."
        )
    check_sfreq(sfreq, allow_none=False)
    if fixed_duration is not None:
        if not fixed_duration > 0:
            raise ValueError(f"fixed_duration must be positive seconds, got {fixed_duration}.")
        lo = hi = float(fixed_duration)
    else:
        lo, hi = (float(v) for v in cue_duration)
        if not 0 < lo <= hi:
            raise ValueError(
                f"cue_duration must be (min, max) with 0 < min <= max, got {cue_duration}."
            )
    if signal_strength < 0:
        raise ValueError(f"signal_strength must be non-negative, got {signal_strength}.")

    seeds = check_random_state(random_state).randint(np.iinfo(np.int32).max, size=int(n_days))
    X, y, day, continuous = [], [], [], []
    for d, seed in enumerate(seeds):
        rng = np.random.default_rng(seed)
        labels = rng.permutation(np.resize(np.arange(n_cells), int(n_trials_per_day)))
        durations = np.round(rng.uniform(lo, hi, len(labels)) * sfreq).astype(np.int64)
        data, onsets = _day_recording(
            rng, labels, durations, (n_rows, n_cols), float(sfreq), float(signal_strength)
        )
        X.extend(data[:, o : o + n] for o, n in zip(onsets, durations, strict=True))
        y.append(labels)
        day.append(np.full(len(labels), d))
        if return_continuous:
            events = pd.DataFrame({"onset": onsets, "duration": durations, "label": labels})
            continuous.append({"data": data, "events": events})

    if fixed_duration is not None:
        X = np.stack(X)
    out = Bunch(
        X=X,
        y=np.concatenate(y).astype(np.int64),
        day=np.concatenate(day).astype(np.int64),
        sfreq=float(sfreq),
        ch_names=list(VIG48_CHANNELS),
        grid_shape=(n_rows, n_cols),
    )
    if return_continuous:
        out["continuous"] = continuous
    return out
