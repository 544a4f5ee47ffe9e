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
from dataclasses import dataclass

import numpy as np

__all__ = ["SCALINGS", "InputScaling", "fit_input_scaling"]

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
        If every channel is constant: there is no signal to learn from.
    """
    check_scaling(scaling)
    data = windows.astype(np.float64, copy=False)
    n_chans = data.shape[1]
    per_channel = data.transpose(1, 0, 2).reshape(n_chans, -1)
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
