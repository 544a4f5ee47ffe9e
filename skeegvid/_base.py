"""What both estimators share: input preparation, splits, skorch nets, inference."""

from __future__ import annotations

import warnings
from contextlib import contextmanager

import numpy as np
import torch
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from ._prepared import PreparedTrials
from ._serialization import dump_module, load_module, upgrade_state
from .nn.data import EventCollator, EventDataset
from .scaling import InputScaling, amplitude_level, check_amplitudes, fit_input_scaling
from .validation import check_sfreq, check_trials, check_window_length
from .windows import event_rows, event_train_val_split, to_windows, trial_index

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
    def _resolve_window_size(self, sfreq: float | None, *, warn: bool = True) -> int:
        if self.window_size is not None:
            size = int(self.window_size)
            if size < 1:
                raise ValueError(f"window_size must be a positive integer, got {self.window_size}.")
            return size
        if sfreq is not None:
            return int(round(sfreq))  # one-second windows (method §1)
        if warn:
            warn_user(
                f"{type(self).__name__}: the sampling rate is unknown (array input and "
                f"sfreq=None), so windows are {DEFAULT_WINDOW_SIZE} samples, i.e. 1 s only at "
                "250 Hz. Pass sfreq= (e.g. 250 for BCI IV, 256 for Muse) or window_size= to "
                "set it.",
                stacklevel=5,
            )
        return DEFAULT_WINDOW_SIZE

    def _validate_fit_input(self, X):
        """Validate training trials once; learn channels, sampling rate and window size.

        Returns
        -------
        X : validated trials (float32 array or list of arrays)
        info : TrialInfo
        """
        X, info = check_trials(X)
        self._adopt_input_info(info)
        check_window_length(info.n_times, info.n_chans, self.window_size_)
        return X, info

    def _adopt_input_info(self, info, *, warn: bool = True) -> None:
        """Set ``n_chans_``, ``window_size_``, ``sfreq_`` and ``ch_names_`` from ``info``.

        ``warn=False`` when another estimator already validated the same data
        and warned about an unknown sampling rate.
        """
        check_sfreq(self.sfreq)  # NaN or inf would fail later as an obscure int() error
        sfreq = info.sfreq if info.sfreq is not None else self.sfreq
        if (
            info.sfreq is not None
            and self.sfreq is not None
            and not np.isclose(info.sfreq, self.sfreq)
        ):
            source = "The braindecode dataset has" if info.container == "dataset" else "Epochs have"
            raise ValueError(
                f"{source} sfreq={info.sfreq} Hz but the estimator was given sfreq={self.sfreq}."
            )
        self.window_size_ = self._resolve_window_size(sfreq, warn=warn)
        self.n_chans_ = info.n_chans
        self.sfreq_ = sfreq
        self.ch_names_ = info.ch_names  # only Epochs carry them

    def _copy_input_info(self, other: ContextEstimatorMixin) -> None:
        """Take ``other``'s fitted input shape (channels, window, sampling rate, names)."""
        for name in ("n_chans_", "window_size_", "sfreq_", "ch_names_"):
            setattr(self, name, getattr(other, name))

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
    def _split_events(self, n_events: int, stratify, random_state):
        """Training and validation events, stratified by the encoded labels.

        With partial labels (``-1`` = unlabelled) only the labelled events are
        split, exactly as they would be without the unlabelled ones, and every
        unlabelled event goes to training: validation, and so model selection,
        never depends on them.
        """
        if stratify is None or np.all(stratify < 0):
            return event_train_val_split(n_events, self.val_ratio, random_state)
        labeled = np.flatnonzero(stratify >= 0)
        train, val = event_train_val_split(
            len(labeled), self.val_ratio, random_state, stratify=stratify[labeled]
        )
        unlabeled = np.flatnonzero(stratify < 0)
        return np.sort(np.concatenate([labeled[train], unlabeled])), labeled[val]

    def _prepare(self, X, info, classes, y_enc, random_state) -> PreparedTrials:
        """Cut validated trials, split them, fit the input scaling: once per fit.

        ``random_state`` seeds the split and is kept as the seed of the
        networks (see :class:`~skeegvid._prepared.PreparedTrials`).
        """
        raw, counts = to_windows(X, self.window_size_)
        train_events, val_events = self._split_events(len(counts), y_enc, random_state)
        rows = event_rows(counts, self._scaling_events(train_events, y_enc))
        scaling = fit_input_scaling(raw[rows], self.scaling)
        if scaling is None:
            n_chans = raw.shape[1]
            scaling = InputScaling(center=np.zeros(n_chans), scale=np.ones(n_chans))
        bank = scaling.apply(raw)
        return PreparedTrials(
            bank=bank,
            counts=counts,
            y_enc=y_enc,
            classes=classes,
            train_events=train_events,
            val_events=val_events,
            scaling=scaling,
            input_level=amplitude_level(bank, rows),
            info=info,
            seed=random_state,
        )

    @staticmethod
    def _scaling_events(train_events: np.ndarray, y_enc: np.ndarray) -> np.ndarray:
        """The training events the input scaling is measured on: the labelled ones when
        some are (unlabelled trials, e.g. a test session's EEG, never set it), else all."""
        labeled = train_events[y_enc[train_events] >= 0]
        return labeled if len(labeled) else train_events

    def _events_per_batch(self, n_samples_per_event: np.ndarray) -> int:
        # batch_size counts contexts; a batch holds whole events (one encoder
        # pass per window), so convert it to events per batch.
        mean = float(np.mean(n_samples_per_event)) if len(n_samples_per_event) else 1.0
        return max(1, int(round(self.batch_size / max(mean, 1.0))))

    # -- training (both stages) ---------------------------------------------------
    def _train_net(
        self,
        module,
        criterion,
        bank: np.ndarray,
        counts: np.ndarray,
        y_enc: np.ndarray,
        train_events: np.ndarray,
        val_events: np.ndarray,
        *,
        include_last: bool,
        terms: list[str],
        ema_decay: float | None,
        batch_counts: np.ndarray,
        selection=None,
        monitor: str = "valid_loss",
        param_groups: list | None = None,
        history_dropout: float = 0.0,
        **criterion_params,
    ) -> None:
        """Train ``module`` with skorch on event batches; set ``module_`` and ``history_``.

        The one training path of both stages: AdamW (the fused kernel where
        torch has one), a predefined validation split by whole events,
        per-term scores, early stopping with the best weights restored, and
        the EMA update when ``ema_decay`` is given. ``selection`` is a
        ``score(terms) -> float`` recorded per epoch as ``*_selection``
        (Stage 1; see
        :meth:`~skeegvid.nn.objectives.Stage1Criterion.selection_score`), and
        ``monitor`` what early stopping watches; ``param_groups`` (skorch's
        ``(pattern, options)`` pairs) gives parameters their own learning rate,
        and ``history_dropout`` is the training batches' (see
        :class:`~skeegvid.nn.data.EventCollator`).
        """
        from skorch.helper import predefined_split

        from ._net import ContextNet, make_callbacks

        train_ds = EventDataset(bank, counts, y_enc, events=train_events)
        has_valid = len(val_events) > 0
        valid_ds = EventDataset(bank, counts, y_enc, events=val_events) if has_valid else None
        collate = EventCollator(self.n_history, include_last=include_last)
        net = ContextNet(
            module=module,
            criterion=criterion,
            **{f"criterion__{name}": value for name, value in criterion_params.items()},
            optimizer=torch.optim.AdamW,
            lr=self.lr,
            optimizer__weight_decay=self.weight_decay,
            **({"optimizer__param_groups": param_groups} if param_groups else {}),
            # One fused kernel per step instead of a loop over parameters: the
            # same update rule, fewer kernel launches.
            **({"optimizer__fused": True} if _has_fused_adamw(self.device) else {}),
            batch_size=self._events_per_batch(batch_counts),
            max_epochs=self.max_epochs,
            train_split=predefined_split(valid_ds) if has_valid else None,
            iterator_train__shuffle=True,
            iterator_train__collate_fn=EventCollator(
                self.n_history, include_last=include_last, history_dropout=history_dropout
            ),
            iterator_valid__collate_fn=collate,
            callbacks=make_callbacks(
                terms,
                patience=self.patience,
                has_valid=has_valid,
                decay=ema_decay,
                extra=self.callbacks,
                selection=selection,
                monitor=monitor if has_valid else "valid_loss",
            ),
            device=self.device,
            verbose=self.verbose,
        )
        net.fit(train_ds, y=None)
        self.train_events_, self.val_events_ = train_events, val_events
        self.module_ = net.module_
        self.history_ = net.history
        self.n_epochs_ = len(net.history)
        self.selected_epoch_ = _selected_epoch(net)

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

    def _adopt_scaling(self, data: PreparedTrials) -> None:
        """Keep the input scaling that :meth:`_prepare` fitted (applied at predict time)
        and the training windows' amplitude level (what predict compares with)."""
        self.input_center_, self.input_scale_ = data.scaling.center, data.scaling.scale
        self.input_level_ = data.input_level

    def _scale(self, bank: np.ndarray) -> np.ndarray:
        return InputScaling(center=self.input_center_, scale=self.input_scale_).apply(bank)

    def _windows(self, X):
        """Cut validated trials into windows and apply the fitted input scaling."""
        bank, counts = to_windows(X, self.window_size_)
        return self._scale(bank), counts

    def _predict_windows(self, X, keys) -> tuple[dict, np.ndarray]:
        """Validate ``X``, cut it once and run the fitted module on every window.

        Returns the outputs named by ``keys`` (windows in trial order) and the
        number of windows of each trial.
        """
        X = self._validate_predict_input(X)
        bank, counts = self._windows(X)
        check_amplitudes(bank, counts, getattr(self, "input_level_", None), type(self).__name__)
        out = self._forward_all(self.module_, bank, counts, keys, self._events_per_batch(counts))
        return out, counts

    def window_trial_index(self, X) -> np.ndarray:
        """Trial index of each window of the per-window methods (no network run).

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.

        Returns
        -------
        ndarray of shape (n_windows_total,)
        """
        X = self._validate_predict_input(X)
        lengths = [X.shape[2]] * len(X) if isinstance(X, np.ndarray) else [x.shape[1] for x in X]
        return trial_index(np.asarray(lengths) // self.window_size_)

    # -- saving ------------------------------------------------------------------
    def save(self, path, **kwargs):
        """Save without pickle (JSON + safetensors); see :func:`skeegvid.persistence.save`.

        Parameters
        ----------
        path : str or path-like
            A folder, or a file name ending in ``.zip``.
        **kwargs
            Passed to :func:`skeegvid.persistence.save` (e.g. ``overwrite=True``).

        Returns
        -------
        pathlib.Path
            Where it was written.
        """
        from .persistence import save

        return save(self, path, **kwargs)

    @classmethod
    def load(cls, path, **kwargs):
        """Load a save of this class; see :func:`skeegvid.persistence.load`.

        Parameters
        ----------
        path : str or path-like
            What :meth:`save` wrote.
        **kwargs
            Passed to :func:`skeegvid.persistence.load` (e.g. ``device="cpu"``).
        """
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
        upgrade_state(state)  # a pickle from an older skeegvid
        for name, value in list(state.items()):
            if isinstance(value, _PickledModule):
                state[name] = load_module(value.payload)
        self.__dict__.update(state)


def _has_fused_adamw(device) -> bool:
    """Whether torch's fused AdamW runs on ``device`` (CPU and CUDA in torch >= 2.4)."""
    return torch.device(device).type in ("cpu", "cuda")


def _selected_epoch(net) -> int:
    """The epoch whose weights the net holds after ``fit``.

    skorch's EarlyStopping with ``load_best`` restores its ``best_epoch_`` at
    the end of training; otherwise the weights are the last epoch's.
    """
    from skorch.callbacks import EarlyStopping

    for _, callback in net.callbacks_:
        if isinstance(callback, EarlyStopping) and callback.load_best:
            return int(callback.best_epoch_)
    return int(net.history[-1, "epoch"])


class _PickledModule:
    """Marker around the bytes of a module in a pickled estimator."""

    def __init__(self, payload: bytes | None):
        self.payload = payload


def warn_user(message: str, category=UserWarning, stacklevel: int = 3) -> None:
    """Warn, pointing at the caller of the estimator method."""
    warnings.warn(message, category, stacklevel=stacklevel)
