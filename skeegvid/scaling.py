"""Input scaling fitted inside the estimators, so that units cannot matter.

The same recording reaches an estimator in Volts (``mne.Epochs.get_data()``,
MOABB arrays before 1.7), in microvolts (MOABB 1.7, braindecode datasets) or
as raw ADC counts. Networks initialised for unit-variance input train at
chance on amplitudes of 1e-5, and nothing tells the user. So both
estimators standardise their windows with statistics measured on the
training windows in ``fit`` (never on validation or test windows, following
the study's rule that data-dependent statistics come from training windows
only) and apply them unchanged at predict time.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "SCALINGS",
    "InputScaling",
    "amplitude_level",
    "check_amplitudes",
    "check_finite_statistics",
    "fit_input_scaling",
]

#: Accepted values of the estimators' ``scaling`` parameter.
SCALINGS = ("global", "channel", None)

# Channel standard deviations outside this range are not plausible in
# microvolts (EEG is roughly 1-100 µV): Volts give ~1e-5.
_PLAUSIBLE_STD = (1e-2, 1e4)


@dataclass(frozen=True)
class InputScaling:
    """Per-channel centre and scale applied to every window."""

    center: np.ndarray
    scale: np.ndarray

    def apply(self, windows: np.ndarray) -> np.ndarray:
        """Return ``(windows - center) / scale`` as float32 (computed in float64)."""
        out = (windows.astype(np.float64) - self.center[:, None]) / self.scale[:, None]
        return out.astype(np.float32)


def check_scaling(scaling) -> None:
    """Raise if ``scaling`` is not one of :data:`SCALINGS`."""
    if scaling not in SCALINGS:
        raise ValueError(f"scaling must be one of {SCALINGS}, got {scaling!r}.")


def fit_input_scaling(windows: np.ndarray, scaling: str | None) -> InputScaling | None:
    """Measure the input scaling on training windows.

    Parameters
    ----------
    windows : ndarray of shape (n_windows, n_chans, n_times)
        The training windows (validation windows excluded).
    scaling : {"global", "channel", None}
        ``"global"``: each channel's mean, and one standard deviation pooled
        over channels, which keeps their relative amplitudes (a pure change of
        units); ``"channel"``: each channel's mean and standard deviation;
        ``None``: no scaling (a warning is raised when the amplitudes look
        like Volts).

    Returns
    -------
    InputScaling or None
        None when ``scaling`` is None.

    Raises
    ------
    ValueError
        If every channel is constant: there is no signal to learn from; or if
        a channel's centre or scale is not finite (values whose square
        overflows float64, e.g. 1e300), naming the channel and the window.
    """
    check_scaling(scaling)
    data = windows.astype(np.float64, copy=False)
    n_chans = data.shape[1]
    per_channel = data.transpose(1, 0, 2).reshape(n_chans, -1)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is checked below
        std = per_channel.std(axis=1)
    if scaling is None:
        _warn_if_implausible(std)
        return None
    if not np.any(std > 0):
        raise ValueError(
            "Every channel of the training trials is constant (standard deviation 0): "
            "there is no signal to learn from."
        )
    center = per_channel.mean(axis=1)
    if scaling == "global":
        # One scale for all channels (the pooled standard deviation around each
        # channel's mean): a change of units, nothing more.
        scale = np.full(n_chans, np.sqrt(np.mean(std**2)))
    else:
        scale = std.copy()
        flat = scale == 0
        if flat.any():
            warnings.warn(
                f"Channel(s) {np.flatnonzero(flat).tolist()} are constant in the training "
                "trials; they are centred but not rescaled.",
                UserWarning,
                stacklevel=4,
            )
            scale[flat] = 1.0
    check_finite_statistics(center, scale, data, what="training window", prefix="Input scaling: ")
    return InputScaling(center=center, scale=scale)


def _warn_if_implausible(std: np.ndarray) -> None:
    typical = float(np.median(std))
    low, high = _PLAUSIBLE_STD
    if 0 < typical < low or typical > high:
        unit = "Volts" if typical < low else "raw counts"
        warnings.warn(
            f"scaling=None but the channels' typical standard deviation is {typical:.3g}, "
            f"which looks like {unit}, not microvolts; networks train at chance on such "
            "amplitudes. Use scaling='global' (the default) or 'channel', or convert the "
            "data to µV.",
            UserWarning,
            stacklevel=4,
        )


def check_finite_statistics(
    center: np.ndarray,
    scale: np.ndarray,
    trials: np.ndarray | Sequence[np.ndarray],
    *,
    what: str = "trial",
    ids: Sequence[int] | None = None,
    ch_names: Sequence[str] | None = None,
    prefix: str = "",
) -> None:
    """Raise if a fitted per-channel centre or scale is not finite, naming the culprit.

    Finite input can still overflow: the square of 1e300 is inf in float64. A
    scale of inf would zero that channel for every later input, silently.

    Parameters
    ----------
    center, scale : ndarray of shape (n_chans,)
        The fitted statistics.
    trials : ndarray of shape (n, n_chans, n_times) or sequence of 2-D arrays
        What they were measured on.
    what : str, default="trial"
        What one entry of ``trials`` is called in the message ("trial", "window").
    ids : sequence of int, optional
        The number of each entry of ``trials`` in the user's input (when the
        statistics came from a subset); by default ``0..n-1``.
    ch_names : sequence of str, optional
        Channel names, shown next to the channel index.
    prefix : str, optional
        Put in front of the message (e.g. the estimator's name).

    Returns
    -------
    None
    """
    bad = ~(np.isfinite(center) & np.isfinite(scale))
    if not bad.any():
        return
    chans = np.flatnonzero(bad)
    # (trial, bad channel) peaks: the largest is the culprit (with one pooled
    # scale, every channel's is inf, not only the culprit's).
    peaks = np.array([np.max(np.abs(t[chans]), axis=-1) for t in trials])
    worst, which = np.unravel_index(int(np.argmax(peaks)), peaks.shape)
    chan = int(chans[which])
    name = f" ({ch_names[chan]})" if ch_names is not None else ""
    raise ValueError(
        f"{prefix}the scale of channel {chan}{name} is not finite: its values reach "
        f"{peaks[worst, which]:.3g} ({what} {worst if ids is None else int(ids[worst])}), and "
        "their square overflows. A scale of inf would zero that channel for every later "
        "input. Remove or repair that trial (check its units; RobustClipper clips outliers)."
    )


#: Predict-time amplitudes further than this factor from the training windows'
#: (either way) warn. For the batch as a whole (the median window): 100 catches
#: every unit mix-up (mV or V for µV is 1e3 or 1e6) and is far beyond
#: session-to-session drift (a few times). For a single window: 1e3, beyond an
#: eye blink or a movement artefact (tens of times the background EEG).
BATCH_FACTOR = 1e2
WINDOW_FACTOR = 1e3
_CHUNK = 4096  # windows per pass: bounds the temporary copies


def _window_levels(windows: np.ndarray) -> np.ndarray:
    """Amplitude of each window: the median over channels of the mean absolute
    deviation from the window's channel mean (robust to one flat or wild channel,
    blind to DC offsets)."""
    out = np.empty(len(windows))
    for start in range(0, len(windows), _CHUNK):
        w = windows[start : start + _CHUNK].astype(np.float64)
        dev = np.abs(w - w.mean(axis=2, keepdims=True)).mean(axis=2)
        out[start : start + _CHUNK] = np.median(dev, axis=1)
    return out


def amplitude_level(windows: np.ndarray, rows: np.ndarray | None = None) -> float:
    """The typical amplitude of (scaled) training windows, for :func:`check_amplitudes`.

    Parameters
    ----------
    windows : ndarray of shape (n_windows, n_chans, n_times)
        Windows as the network sees them (after the input scaling).
    rows : ndarray of int, optional
        The training windows among them; all by default.

    Returns
    -------
    float
        The median over windows of each window's amplitude.
    """
    rows = np.arange(len(windows)) if rows is None else np.asarray(rows)
    if not len(rows):
        return 0.0
    # windows[rows] copies: a chunk at a time.
    levels = [_window_levels(windows[rows[i : i + _CHUNK]]) for i in range(0, len(rows), _CHUNK)]
    levels = np.concatenate(levels)
    return float(np.median(levels))


def check_amplitudes(
    windows: np.ndarray, counts: np.ndarray, fitted: float | None, estimator: str = ""
) -> None:
    """Warn when predict-time amplitudes are orders of magnitude off the training ones.

    Such input (other units, a corrupt trial) gives confident, meaningless
    predictions: saturated probabilities at 1e30 times the training scale.

    Parameters
    ----------
    windows : ndarray of shape (n_windows, n_chans, n_times)
        The windows to predict, after the fitted input scaling.
    counts : ndarray of shape (n_trials,)
        Windows per trial (to name the trials).
    fitted : float or None
        :func:`amplitude_level` of the training windows (``input_level_``);
        None (a model saved before it existed) or 0 skips the check.
    estimator : str, optional
        Name put in front of the message.

    Returns
    -------
    None
    """
    if fitted is None or not fitted > 0 or not len(windows):
        return
    ratio = _window_levels(windows) / fitted
    batch = float(np.median(ratio))
    wild = (ratio > WINDOW_FACTOR) | (ratio < 1 / WINDOW_FACTOR)
    prefix = f"{estimator}: " if estimator else ""
    if batch > BATCH_FACTOR or batch < 1 / BATCH_FACTOR:
        if batch > 0:
            what = (
                f"the input's amplitudes are {batch:.3g} times those of the training data (a "
                "unit mix-up? Volts where fit had µV is a factor of 1e-06). Give it the units "
                f"fit was given: multiply X by about {10 ** -round(np.log10(batch)):g}."
            )
        else:
            what = "the input is flat (constant windows), unlike the training data."
        warnings.warn(
            f"{prefix}{what} Outputs for such input are meaningless.", UserWarning, stacklevel=4
        )
    elif wild.any():
        trials = np.unique(np.repeat(np.arange(len(counts)), counts)[wild])
        warnings.warn(
            f"{prefix}{int(wild.sum())} of {len(ratio)} window(s) (trial(s) "
            f"{trials[:10].tolist()}{'...' if len(trials) > 10 else ''}) have amplitudes "
            f"more than {WINDOW_FACTOR:g} times above or below the training data's (flat or "
            "corrupt EEG?); their outputs are meaningless. Repair or leave out those trials.",
            UserWarning,
            stacklevel=4,
        )
