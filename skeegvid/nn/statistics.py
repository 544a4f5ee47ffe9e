"""The statistical branch's fixed features of one window (method §4).

Per-channel amplitude descriptors, the correlations between channels and a
binned log-power spectrum; :class:`~skeegvid.nn.encoder.EEGVIDEncoder` maps
them to ``z_stat`` with an MLP.
"""

from __future__ import annotations

import functools

import numpy as np
import torch

__all__ = [
    "DESCRIPTOR_NAMES",
    "SPECTRAL_BAND",
    "n_statistical_features",
    "statistical_descriptors",
    "statistical_features",
]

#: Names of the six per-channel descriptors, in the order they are concatenated.
DESCRIPTOR_NAMES = ("mean", "std", "rms", "mean_abs", "diff_std", "line_length")

#: Band covered by the spectral bins when ``sfreq`` is known (the band-pass of method §3).
SPECTRAL_BAND = (0.5, 45.0)

_LOG_EPS = 1e-10
_CORR_EPS = 1e-8


def _spectral_bin_matrix(
    n_times: int, n_bins: int, sfreq: float | None, device: torch.device, dtype: torch.dtype
) -> torch.Tensor:
    """Averaging matrix of shape ``(n_freqs, n_bins)`` from rfft power to bins.

    Built once per ``(n_times, n_bins, sfreq)`` (cached): it was rebuilt on every
    forward pass, a fifth of a millisecond of each online decision.
    """
    # int(): a cache key, and under torch.jit.trace (online/accel.py) sizes are traced
    # values; as ints the matrix becomes a constant of the trace.
    mat = _bin_matrix(int(n_times), int(n_bins), None if sfreq is None else float(sfreq))
    return mat.to(device=device, dtype=dtype)


@functools.lru_cache(maxsize=64)
def _bin_matrix(n_times: int, n_bins: int, sfreq: float | None) -> torch.Tensor:
    """The matrix of :func:`_spectral_bin_matrix` as a CPU float64 tensor (never modified).

    With ``sfreq`` the bins split :data:`SPECTRAL_BAND` (capped at Nyquist) into
    equal-width bands; without it they split the non-DC rfft frequencies into
    ``n_bins`` equal contiguous groups. A band that holds no rfft frequency
    (very short windows) takes the frequency nearest to its centre, so every bin
    is defined.
    """
    n_freqs = n_times // 2 + 1
    if sfreq is not None:
        freqs = np.fft.rfftfreq(n_times, d=1.0 / float(sfreq))
        lo, hi = SPECTRAL_BAND[0], min(SPECTRAL_BAND[1], float(sfreq) / 2.0)
        edges = np.linspace(lo, hi, n_bins + 1)
    else:
        # Frequencies in units of rfft index; DC (index 0) is left out because the
        # channel mean is already a descriptor.
        freqs = np.arange(n_freqs, dtype=float)
        edges = np.linspace(1.0, n_freqs, n_bins + 1) if n_freqs > 1 else np.zeros(n_bins + 1)
    mat = np.zeros((n_freqs, n_bins))
    for b in range(n_bins):
        last = b == n_bins - 1
        inside = (freqs >= edges[b]) & ((freqs <= edges[b + 1]) if last else (freqs < edges[b + 1]))
        if not inside.any():
            inside = np.zeros(n_freqs, dtype=bool)
            inside[np.argmin(np.abs(freqs - 0.5 * (edges[b] + edges[b + 1])))] = True
        mat[inside, b] = 1.0 / inside.sum()
    return torch.from_numpy(mat)


def statistical_descriptors(
    x: torch.Tensor, sfreq: float | None = None, n_bins: int = 8
) -> dict[str, torch.Tensor]:
    """Per-window statistical descriptors of the statistical branch (method §4).

    Everything is computed on the whole batch at once (no Python loop over
    windows). Standard deviations are population ones (``ddof=0``).

    Parameters
    ----------
    x : tensor of shape (batch, n_chans, n_times)
        Windows.
    sfreq : float or None
        Sampling frequency in Hz. When given, the spectral bins split
        0.5–45 Hz (capped at Nyquist) into ``n_bins`` equal bands; otherwise
        they split the non-DC rfft frequencies into ``n_bins`` equal groups.
    n_bins : int
        Number of spectral bins per channel.

    Returns
    -------
    descriptors : dict of str to tensor
        ``"mean"``, ``"std"``, ``"rms"``, ``"mean_abs"``, ``"diff_std"``
        (std of the first difference) and ``"line_length"`` (MEAN absolute
        first difference, so it does not grow with the window length), each
        ``(batch, n_chans)``; ``"corr"``, the Pearson correlations of the
        channel pairs ``i < j`` in ``numpy.triu_indices(n_chans, k=1)`` order,
        ``(batch, n_chans * (n_chans - 1) // 2)``; ``"log_power"``,
        ``log(mean |rfft(x)|^2 / n_times + 1e-10)`` over each bin,
        ``(batch, n_chans, n_bins)``.
    """
    if x.ndim != 3:
        raise ValueError(
            f"Expected windows of shape (batch, n_chans, n_times), got {tuple(x.shape)}."
        )
    n_chans, n_times = x.shape[1], x.shape[2]
    if n_times < 2:
        raise ValueError(f"Windows need at least 2 samples, got n_times={n_times}.")
    mean = x.mean(dim=-1)
    centred = x - mean.unsqueeze(-1)
    var = centred.pow(2).mean(dim=-1)
    diff = x.diff(dim=-1)
    out = {
        "mean": mean,
        "std": var.sqrt(),
        "rms": x.pow(2).mean(dim=-1).sqrt(),
        "mean_abs": x.abs().mean(dim=-1),
        "diff_std": diff.std(dim=-1, correction=0),
        "line_length": diff.abs().mean(dim=-1),
    }
    # Pearson correlation from the centred covariance; the eps keeps flat
    # channels at correlation 0 instead of NaN.
    cov = centred @ centred.transpose(1, 2) / n_times
    inv_std = torch.rsqrt(var + _CORR_EPS)
    corr = cov * inv_std.unsqueeze(-1) * inv_std.unsqueeze(-2)
    iu = torch.triu_indices(n_chans, n_chans, offset=1, device=x.device)
    out["corr"] = corr[:, iu[0], iu[1]]
    power = torch.fft.rfft(x, dim=-1).abs().pow(2) / n_times
    bins = _spectral_bin_matrix(n_times, n_bins, sfreq, x.device, power.dtype)
    out["log_power"] = torch.log(power @ bins + _LOG_EPS)
    return out


def statistical_features(
    x: torch.Tensor, sfreq: float | None = None, n_bins: int = 8
) -> torch.Tensor:
    """Flat statistical feature vector: descriptors, correlations, log-power.

    Returns
    -------
    features : tensor of shape (batch, n_statistical_features(n_chans, n_bins))
        The six descriptors (``(batch, 6 * n_chans)``, descriptor-major), then
        ``"corr"``, then ``"log_power"`` flattened channel-major.
    """
    d = statistical_descriptors(x, sfreq=sfreq, n_bins=n_bins)
    parts = [torch.stack([d[name] for name in DESCRIPTOR_NAMES], dim=1).flatten(1)]
    parts += [d["corr"], d["log_power"].flatten(1)]
    return torch.cat(parts, dim=1)


def n_statistical_features(n_chans: int, n_bins: int = 8) -> int:
    """Length of :func:`statistical_features` for ``n_chans`` channels."""
    return len(DESCRIPTOR_NAMES) * n_chans + n_chans * (n_chans - 1) // 2 + n_chans * n_bins
