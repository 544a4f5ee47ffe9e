"""The study's preprocessing (method §3) made causal, with state carried across chunks.

Offline, :func:`skeegvid.preprocessing.make_preprocessing` sees whole trials:
it interpolates non-finite values, clips each trial with its own robust
statistics, band-passes forward and backward (zero phase) and smooths with a
centred kernel. None of that can run on a live stream, where the future is
unknown. :class:`CausalPreprocessor` keeps the same parameters (the fitted
second-order sections, ``z``, the kernel size, the training means and scales)
and replaces each step by its causal counterpart:

============  ======================================  ==========================================
step          offline (zero phase, whole trial)        online (causal, state carried)
============  ======================================  ==========================================
repair        linear interpolation over time           hold the channel's last finite value
                                                       (also for values beyond ``max_abs``)
clip          median ± z·σ of the trial itself         median ± z·σ of the previous block of
                                                       ``block_size`` samples (1 s); in the
                                                       first block, of the samples before
band-pass     ``sosfiltfilt``: |H|², zero phase,       ``sosfilt`` with carried ``zi``: |H|
              -6 dB at the edges                       (``passes=1``, -3 dB at the edges) or |H|²
                                                       (``passes=2``), non-linear phase, a
                                                       group delay, a start-up transient
smooth        centred boxcar (zero phase)              trailing boxcar: ``(k - 1) / 2`` samples
                                                       of delay
standardize   training ``mean_`` / ``scale_``          the same, unchanged
============  ======================================  ==========================================

The state makes the output independent of how the stream is chunked: feeding
a recording in one call or in chunks of any size gives the same samples, to
the last bit (the operations run in the same order on the same numbers).

Corrupt input never poisons the state for good: a value beyond ``max_abs`` is
repaired like a NaN (so a 1e200 glitch cannot saturate the filters for
minutes), and filter state that went non-finite anyway (``repair=False``) is
reset, counted in ``n_resets_``.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import sosfilt, sosfilt_zi

__all__ = ["CausalPreprocessor", "make_causal"]

# The robust scale of RobustClipper (method §3, step 2).
_MAD_TO_STD = 1.4826
_MEANAD_TO_STD = 1.2533


class CausalPreprocessor:
    """Causal, stateful version of the study's preprocessing chain.

    Parameters
    ----------
    n_chans : int
        Number of channels of the stream.
    sos : ndarray of shape (n_sections, 6), optional
        Band-pass second-order sections (``BandPassFilter.sos_``); None: no band-pass.
    passes : {1, 2}, default=1
        Causal passes of the band-pass: 1 is the plain causal Butterworth (``|H|``),
        2 runs it twice to match the offline magnitude response ``|H|²`` (twice the
        delay).
    clip_z : float or None, default=None
        Robust z-score of the clipping (``RobustClipper.z``); None: no clipping.
    block_size : int, default=250
        Samples per clipping block (one window: 1 s).
    smoothing : int or None, default=None
        Trailing boxcar size (``Smoother.kernel_size``); None or 1: none.
    mean, scale : ndarray of shape (n_chans,), optional
        Training standardisation (``ChannelStandardizer.mean_`` / ``scale_``).
    repair : bool, default=True
        Replace NaN/inf by the channel's last finite value (0 before any).
    max_abs : float, default=1e15
        Values of larger magnitude are repaired as if non-finite: no EEG is that
        large in any unit (1e15 µV is a gigavolt), and the network's float32
        arithmetic would overflow on them.

    Attributes
    ----------
    n_repaired_ : int
        Non-finite values replaced since the last :meth:`reset`.
    n_clipped_ : int
        Values clipped since the last :meth:`reset`.
    n_seen_ : int
        Samples processed since the last :meth:`reset`.
    n_out_of_range_ : int
        Finite values beyond ``max_abs`` among them (a corrupt device, or units).
    n_resets_ : int
        Times the filter state went non-finite and was reset (since :meth:`reset`).
    last_repaired_ : ndarray of shape (n_samples,) of int
        Values repaired at each sample of the last :meth:`process` call.
    """

    def __init__(
        self,
        n_chans: int,
        *,
        sos: np.ndarray | None = None,
        passes: int = 1,
        clip_z: float | None = None,
        block_size: int = 250,
        smoothing: int | None = None,
        mean: np.ndarray | None = None,
        scale: np.ndarray | None = None,
        repair: bool = True,
        max_abs: float = 1e15,
    ):
        if passes not in (1, 2):
            raise ValueError(f"passes must be 1 or 2, got {passes!r}.")
        if int(block_size) < 2:
            raise ValueError(f"block_size must be at least 2 samples, got {block_size}.")
        if smoothing is not None and (int(smoothing) < 1 or int(smoothing) % 2 == 0):
            raise ValueError(f"smoothing must be a positive odd kernel size, got {smoothing!r}.")
        self.n_chans = int(n_chans)
        self.sos = None if sos is None else np.asarray(sos, dtype=np.float64)
        self.passes = int(passes)
        self.clip_z = None if clip_z is None or np.isinf(clip_z) else float(clip_z)
        self.block_size = int(block_size)
        self.smoothing = None if smoothing in (None, 1) else int(smoothing)
        self.mean = None if mean is None else np.asarray(mean, dtype=np.float64).reshape(-1)
        self.scale = None if scale is None else np.asarray(scale, dtype=np.float64).reshape(-1)
        for name, value in (("mean", self.mean), ("scale", self.scale)):
            if value is not None and value.shape != (self.n_chans,):
                raise ValueError(f"{name} has {value.size} values for {self.n_chans} channels.")
        self.repair = bool(repair)
        self.max_abs = float(max_abs)
        self._unit_zi = None if self.sos is None else sosfilt_zi(self.sos)
        self.reset()

    # -- construction -------------------------------------------------------------
    @classmethod
    def from_pipeline(
        cls, steps, n_chans: int, *, block_size: int = 250, passes: int = 1
    ) -> CausalPreprocessor:
        """The causal chain with the parameters of fitted offline steps.

        Parameters
        ----------
        steps : Pipeline, list of (name, transformer) or None
            Fitted transformers of :func:`skeegvid.preprocessing.make_preprocessing`
            (or a subset, in any order the offline pipeline allows); identity
            ``FunctionTransformer`` steps are skipped. None gives a chain that
            only repairs non-finite values.
        n_chans : int
        block_size : int, default=250
            Clipping block (one window).
        passes : {1, 2}, default=1

        Returns
        -------
        CausalPreprocessor

        Raises
        ------
        TypeError
            For a step that has no causal counterpart.
        """
        from sklearn.preprocessing import FunctionTransformer

        # the submodules, not the package: its pipeline module imports online.training
        from ..preprocessing.cleaning import NonFiniteRepair, RobustClipper
        from ..preprocessing.filtering import BandPassFilter, Smoother
        from ..preprocessing.standardization import ChannelStandardizer

        params: dict = {}
        for name, step in _flatten(steps):
            if step is None or step == "passthrough":
                continue
            if isinstance(step, FunctionTransformer) and step.func is None:
                continue
            if isinstance(step, NonFiniteRepair):
                continue  # always on
            if isinstance(step, RobustClipper):
                params["clip_z"] = float(step.z)
            elif callable(getattr(step, "chain", None)):  # CausalBandPass: trained as deployed
                chain = step.chain()
                params.update(sos=chain.sos, clip_z=chain.clip_z, smoothing=chain.smoothing)
                passes, block_size = chain.passes, chain.block_size
            elif isinstance(step, BandPassFilter):
                params["sos"] = step.sos_
            elif isinstance(step, Smoother):
                params["smoothing"] = int(step.kernel_size)
            elif isinstance(step, ChannelStandardizer):
                params["mean"], params["scale"] = step.mean_, step.scale_
            else:
                raise TypeError(
                    f"Preprocessing step {name!r} ({type(step).__name__}) has no causal "
                    "counterpart; online decoding supports the steps of "
                    "skeegvid.preprocessing.make_preprocessing (repair, clip, bandpass, smooth, "
                    "standardize). Pass preprocessing=CausalPreprocessor(...) to build your own."
                )
        return cls(n_chans, block_size=block_size, passes=passes, **params)

    # -- state --------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the stream: the next sample starts a new one."""
        self._last_finite = np.zeros(self.n_chans)
        self._zi = [None] * self.passes
        self._tail = None
        self._limits = None  # (low, high) of the current block
        self._block = np.empty((self.n_chans, 0))
        self._first_block = True  # no full block seen yet: clip with the samples before
        self.n_repaired_ = 0
        self.n_resets_ = 0
        self.n_out_of_range_ = 0
        self.last_repaired_ = np.zeros(0, dtype=int)
        self.n_clipped_ = 0
        self.n_seen_ = 0

    @property
    def delay_samples(self) -> float:
        """Delay of the trailing smoother in samples (the band-pass adds its group delay)."""
        return 0.0 if self.smoothing is None else (self.smoothing - 1) / 2.0

    # -- processing -----------------------------------------------------------------
    def process(self, chunk: np.ndarray) -> np.ndarray:
        """Preprocess the next samples of the stream.

        Parameters
        ----------
        chunk : array-like of shape (n_chans, n_samples)
            The next raw samples, oldest first.

        Returns
        -------
        ndarray of shape (n_chans, n_samples), float64
        """
        x = np.array(chunk, dtype=np.float64, copy=True)
        if x.ndim != 2 or x.shape[0] != self.n_chans:
            raise ValueError(
                f"Expected a chunk of shape ({self.n_chans}, n_samples), got {x.shape}."
            )
        self.last_repaired_ = np.zeros(x.shape[1], dtype=int)
        if x.shape[1] == 0:
            return x
        if self.repair:
            x = self._repair(x)
        if self.clip_z is not None:
            x = self._clip(x)
        if self.sos is not None:
            x = self._bandpass(x)
        if self.smoothing is not None:
            x = self._smooth(x)
        self._check_state()
        if self.mean is not None:
            x = (x - self.mean[:, None]) / self.scale[:, None]
        self.n_seen_ += x.shape[1]
        return x

    def transform(self, X: np.ndarray) -> np.ndarray:
        """Preprocess a whole recording from a fresh state (the offline causal reference).

        Parameters
        ----------
        X : array-like of shape (n_chans, n_samples)

        Returns
        -------
        ndarray of shape (n_chans, n_samples)
        """
        self.reset()
        return self.process(X)

    def _check_state(self) -> None:
        """Reset filter state that went non-finite: it would poison every later sample."""
        state = [zi for zi in self._zi if zi is not None]
        if self._tail is not None:
            state.append(self._tail)
        if all(np.isfinite(s).all() for s in state):
            return
        self._zi = [None] * self.passes
        self._tail = None
        self.n_resets_ += 1

    def _repair(self, x: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            bad = ~(np.abs(x) <= self.max_abs)  # NaN compares False: bad too
        if not bad.any():
            self._last_finite = x[:, -1].copy()
            return x
        self.n_repaired_ += int(bad.sum())
        self.n_out_of_range_ += int(np.count_nonzero(bad & np.isfinite(x)))
        self.last_repaired_ = bad.sum(axis=0)
        for ch in np.flatnonzero(bad.any(axis=1)):
            row = x[ch]
            ok = ~bad[ch]
            # index of the last finite sample at or before each position (-1: none yet)
            idx = np.maximum.accumulate(np.where(ok, np.arange(row.size), -1))
            row[:] = np.where(idx >= 0, row[np.maximum(idx, 0)], self._last_finite[ch])
        self._last_finite = x[:, -1].copy()
        return x

    def _clip(self, x: np.ndarray) -> np.ndarray:
        out = np.empty_like(x)
        pos = 0
        while pos < x.shape[1]:
            room = self.block_size - self._block.shape[1]
            piece = x[:, pos : pos + room]
            if self._first_block:
                piece_out = self._clip_first(piece)
            else:
                low, high = self._limits
                piece_out = np.clip(piece, low, high)
                self.n_clipped_ += int(np.count_nonzero(piece_out != piece))
            out[:, pos : pos + piece.shape[1]] = piece_out
            # statistics of the RAW block, for the next block
            self._block = np.concatenate([self._block, piece], axis=1)
            if self._block.shape[1] == self.block_size:
                self._limits = _robust_limits(self._block, self.clip_z)
                self._block = np.empty((self.n_chans, 0))
                self._first_block = False
            pos += piece.shape[1]
        return out

    def _clip_first(self, piece: np.ndarray) -> np.ndarray:
        """Clip samples of the first block with the statistics of the samples before them.

        From a quarter block on (fewer samples give no robust scale), the limits
        are refreshed every ``block_size // 16`` samples at fixed positions of
        the block, so the output does not depend on the chunking.
        """
        out = piece.copy()
        done = self._block.shape[1]  # samples of the block before this piece
        first, step = max(2, self.block_size // 4), max(1, self.block_size // 16)
        block = np.concatenate([self._block, piece], axis=1)
        for i in range(piece.shape[1]):
            k = done + i  # position in the block
            if k < first:
                continue
            if (k - first) % step == 0 or i == 0:
                anchor = first + ((k - first) // step) * step
                low, high = _robust_limits(block[:, :anchor], self.clip_z)
            out[:, i] = np.clip(piece[:, i], low[:, 0], high[:, 0])
        self.n_clipped_ += int(np.count_nonzero(out != piece))
        return out

    def _bandpass(self, x: np.ndarray) -> np.ndarray:
        for i in range(self.passes):
            if self._zi[i] is None:
                # Steady state for the first sample's level (e.g. an electrode's DC
                # offset), so that a high-pass does not start with a step.
                self._zi[i] = self._unit_zi[:, None, :] * x[None, :, :1]
            x, self._zi[i] = sosfilt(self.sos, x, axis=-1, zi=self._zi[i])
        return x

    def _smooth(self, x: np.ndarray) -> np.ndarray:
        k = self.smoothing
        if self._tail is None:
            self._tail = np.repeat(x[:, :1], k - 1, axis=1)  # the edge repeats, as offline
        ext = np.concatenate([self._tail, x], axis=1)
        n = x.shape[1]
        acc = ext[:, 0:n].copy()
        for i in range(1, k):
            acc += ext[:, i : i + n]
        self._tail = ext[:, -(k - 1) :].copy()
        return acc / k

    def __repr__(self) -> str:
        parts = [f"n_chans={self.n_chans}"]
        if self.clip_z is not None:
            parts.append(f"clip_z={self.clip_z:g}")
        if self.sos is not None:
            parts.append(f"bandpass={len(self.sos)} sections x {self.passes} pass(es)")
        if self.smoothing is not None:
            parts.append(f"smoothing={self.smoothing}")
        if self.mean is not None:
            parts.append("standardize")
        return f"CausalPreprocessor({', '.join(parts)})"


def make_causal(preprocessing, steps, n_chans: int, block_size: int, passes: int = 1):
    """The decoder's chain: ``"auto"`` (from ``steps``), None (repair only) or a given one."""
    if isinstance(preprocessing, CausalPreprocessor):
        if preprocessing.n_chans != n_chans:
            raise ValueError(
                f"The CausalPreprocessor has {preprocessing.n_chans} channels; the model {n_chans}."
            )
        return preprocessing
    if preprocessing is None:
        return CausalPreprocessor(n_chans, block_size=block_size)
    if isinstance(preprocessing, str) and preprocessing == "auto":
        return CausalPreprocessor.from_pipeline(
            steps, n_chans, block_size=block_size, passes=passes
        )
    raise ValueError(
        f"preprocessing must be 'auto', None or a CausalPreprocessor, got {preprocessing!r}."
    )


def _flatten(steps) -> list:
    """``(name, step)`` pairs of a Pipeline or a list of them, nested Pipelines expanded."""
    out = []
    for name, step in [] if steps is None else getattr(steps, "steps", steps):
        if hasattr(step, "steps"):
            out += [(f"{name}__{sub}", s) for sub, s in _flatten(step)]
        else:
            out.append((name, step))
    return out


def _robust_limits(block: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray]:
    """``median ± z * sigma`` per channel, sigma as in :class:`RobustClipper`."""
    med = np.median(block, axis=1, keepdims=True)
    dev = np.abs(block - med)
    sigma = _MAD_TO_STD * np.median(dev, axis=1, keepdims=True)
    fallback = _MEANAD_TO_STD * dev.mean(axis=1, keepdims=True)
    sigma = np.where(sigma > 0, sigma, fallback)
    # A flat block (e.g. a device's zeros before it streams) has no scale: clipping
    # the next block to its constant would erase it.
    sigma = np.where(sigma > 0, sigma, np.inf)
    return med - z * sigma, med + z * sigma
