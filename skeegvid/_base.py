"""What both estimators share: input preparation, splits, skorch nets, inference."""

from __future__ import annotations

import warnings
from contextlib import contextmanager

import numpy as np
import torch
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from ._serialization import dump_module, load_module
from .nn.data import EventCollator, EventDataset
from .validation import check_trials, to_windows
from .windows import event_train_val_split

__all__ = ["ContextEstimatorMixin"]

#: Fallback window length when the sampling rate is unknown: 1 s at 250 Hz.
DEFAULT_WINDOW_SIZE = 250


@contextmanager
def seeded(random_state):
    """Seed torch and numpy inside the block; leave the global RNG untouched.

    skorch's seeding is manual: weight init and the DataLoader's shuffle draw
    from torch's global generator, so fixing it makes a fit reproducible.
    """
    seed = check_random_state(random_state).randint(np.iinfo(np.int32).max)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        state = np.random.get_state()
        np.random.seed(seed)
        try:
            yield seed
        finally:
            np.random.set_state(state)


class ContextEstimatorMixin:
    """Shared machinery of :class:`TLPPretrainer` and :class:`EEGVIDClassifier`.

    Subclasses define the parameters ``n_history``, ``window_size``,
    ``sfreq``, ``batch_size``, ``val_ratio``, ``random_state``, ``device``.
    """

    _modules_to_pickle: tuple[str, ...] = ("module_",)

    # -- input -----------------------------------------------------------------
    def _resolve_window_size(self, sfreq: float | None) -> int:
        if self.window_size is not None:
            size = int(self.window_size)
            if size < 1:
                raise ValueError(f"window_size must be a positive integer, got {self.window_size}.")
            return size
        if sfreq is not None:
            return int(round(sfreq))  # one-second windows (SPEC §1)
        return DEFAULT_WINDOW_SIZE

    def _validate_fit_input(self, X):
        X, info = check_trials(X)
        ch_names = info.ch_names  # only Epochs carry them; X is an array from here on
        sfreq = info.sfreq if info.sfreq is not None else self.sfreq
        if (
            info.sfreq is not None
            and self.sfreq is not None
            and not np.isclose(info.sfreq, self.sfreq)
        ):
            raise ValueError(
                f"Epochs have sfreq={info.sfreq} Hz but the estimator was given sfreq={self.sfreq}."
            )
        window_size = self._resolve_window_size(sfreq)
        X, info = check_trials(X, window_size=window_size)
        self.n_chans_ = info.n_chans
        self.window_size_ = window_size
        self.sfreq_ = sfreq
        self.ch_names_ = ch_names
        return X

    def _validate_predict_input(self, X):
        check_is_fitted(self, "module_")
        X, _ = check_trials(
            X,
            window_size=self.window_size_,
            expected_chans=self.n_chans_,
            expected_sfreq=self.sfreq_,
            expected_ch_names=self.ch_names_,
        )
        return X

    # -- splits and datasets ---------------------------------------------------
    def _split_events(self, n_events: int, stratify=None):
        if stratify is not None and np.all(stratify < 0):
            stratify = None
        return event_train_val_split(n_events, self.val_ratio, self.random_state, stratify=stratify)

    def _events_per_batch(self, n_samples_per_event: np.ndarray) -> int:
        # batch_size counts contexts; a batch holds whole events (one encoder
        # pass per window), so convert it to events per batch.
        mean = float(np.mean(n_samples_per_event)) if len(n_samples_per_event) else 1.0
        return max(1, int(round(self.batch_size / max(mean, 1.0))))

    # -- inference ---------------------------------------------------------------
    def _forward_all(self, module, bank: np.ndarray, counts: np.ndarray, keys, n_events_batch):
        """Run ``module`` in eval mode on every window; concatenate ``keys``."""
        dataset = EventDataset(bank, counts)
        loader = torch.utils.data.DataLoader(
            dataset,
            batch_size=n_events_batch,
            shuffle=False,
            collate_fn=EventCollator(self.n_history, include_last=True),
        )
        device = torch.device(self.device)
        was_training = module.training
        module.eval()
        outputs = {key: [] for key in keys}
        try:
            with torch.no_grad():
                for batch, _ in loader:
                    out = module(batch.to(device))
                    for key in keys:
                        outputs[key].append(out[key].detach().cpu())
        finally:
            module.train(was_training)
        return {key: torch.cat(vals).numpy() for key, vals in outputs.items()}

    def _windows(self, X):
        return to_windows(X, self.window_size_)

    def _predict_windows(self, X, keys) -> tuple[dict, np.ndarray]:
        """Validate ``X``, cut it once and run the fitted module on every window.

        Returns the outputs named by ``keys`` (windows in trial order) and the
        number of windows of each trial.
        """
        X = self._validate_predict_input(X)
        bank, counts = self._windows(X)
        out = self._forward_all(self.module_, bank, counts, keys, self._events_per_batch(counts))
        return out, counts

    def window_trial_index(self, X) -> np.ndarray:
        """Trial index of each window of the per-window methods (no network run)."""
        X = self._validate_predict_input(X)
        lengths = [X.shape[2]] * len(X) if isinstance(X, np.ndarray) else [x.shape[1] for x in X]
        counts = np.asarray(lengths) // self.window_size_
        return np.repeat(np.arange(len(counts)), counts)

    # -- saving ------------------------------------------------------------------
    def save(self, path, **kwargs):
        """Save without pickle (JSON + safetensors); see :func:`skeegvid.persistence.save`."""
        from .persistence import save

        return save(self, path, **kwargs)

    @classmethod
    def load(cls, path, **kwargs):
        """Load a save of this class; see :func:`skeegvid.persistence.load`."""
        from .persistence import load

        est = load(path, **kwargs)
        if not isinstance(est, cls):
            raise TypeError(f"{path} holds a {type(est).__name__}, not a {cls.__name__}.")
        return est

    # -- pickling ----------------------------------------------------------------
    def __getstate__(self):
        state = self.__dict__.copy()
        for name in self._modules_to_pickle:
            if name in state:
                state[name] = _PickledModule(dump_module(state[name]))
        return state

    def __setstate__(self, state):
        for name, value in list(state.items()):
            if isinstance(value, _PickledModule):
                state[name] = load_module(value.payload)
        self.__dict__.update(state)


class _PickledModule:
    """Marker around the bytes of a module in a pickled estimator."""

    def __init__(self, payload: bytes | None):
        self.payload = payload


def warn_user(message: str, category=UserWarning) -> None:
    """Warn, pointing at the caller of the estimator method."""
    warnings.warn(message, category, stacklevel=3)
