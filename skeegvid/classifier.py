"""Stage 2: supervised decoding over the pretrained stack (SPEC §6, §7)."""

from __future__ import annotations

import copy

import numpy as np
import torch
from scipy.special import log_softmax, softmax
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.preprocessing import LabelEncoder
from sklearn.utils.validation import check_is_fitted

from ._base import ContextEstimatorMixin, seeded, warn_user
from .pretrain import TLPPretrainer
from .validation import check_labels

__all__ = ["DECISIONS", "EEGVIDClassifier", "calibrate"]

#: How window decisions become a trial decision.
DECISIONS = ("trial", "vote", "last")


def _unwrap_frozen(pretrain):
    """Return ``(estimator, frozen)`` for a possibly frozen pretrainer."""
    try:
        from sklearn.frozen import FrozenEstimator
    except ImportError:  # pragma: no cover - scikit-learn < 1.6
        return pretrain, False
    if isinstance(pretrain, FrozenEstimator):
        return pretrain.estimator, True
    return pretrain, False


def _is_fitted(estimator) -> bool:
    try:
        check_is_fitted(estimator, "module_")
    except Exception:
        return False
    return True


class EEGVIDClassifier(ContextEstimatorMixin, ClassifierMixin, BaseEstimator):
    """EEG-VID decoder: Stage 1 pretraining, then supervised fine-tuning.

    With the EEG-VID encoder (``module="eegvid"``), Stage 2 keeps the
    Stage 1 encoder, intent branch and predictor and trains a classifier on
    ``u_t = [S_t, c_t, w_t]`` with ``lambda_ce * CE + lambda_coord * L_coord
    + lambda_keep * L_keep`` (SPEC §6). With any other braindecode backbone
    (the "TLP-" variants, SPEC §7), the pretrained backbone goes back under
    its ORIGINAL classifier head and is fine-tuned per window with the same
    policy as the plain backbone, so ``EEGVIDClassifier("EEGNetv4",
    pretrain=False)`` is the matched plain baseline of
    ``EEGVIDClassifier("EEGNetv4")`` (TLP-EEGNet).

    Parameters
    ----------
    module : str, class or nn.Module, default="eegvid"
        The backbone (see :class:`TLPPretrainer`).
    pretrain : bool or TLPPretrainer, default=True
        ``True`` runs Stage 1 with a default :class:`TLPPretrainer` sharing
        this estimator's data settings, seed and validation split; ``False`` is
        the single-stage baseline (same architecture, no Stage 1); an
        unfitted ``TLPPretrainer`` is cloned and fitted in ``fit`` (its
        parameters are reachable as ``pretrain__lambda_cls`` for grid
        search); a fitted one is used as is (Stage 2 only, e.g. to calibrate
        a new user, SPEC §8). ``sklearn.frozen.FrozenEstimator(fitted)``
        keeps a fitted pretrainer fitted through ``clone``.
    grid_shape : (int, int), optional
        ``(N, M)`` grid whose cells are the classes (row ``i // M``, column
        ``i % M``); turns the coordinate loss on. Classes must then be the
        integers ``0 .. N*M - 1``.
    lambda_ce, lambda_coord, lambda_keep : float, default=1.0, 0.1, 0.03
        Stage 2 loss weights (``lambda_cls`` always means Stage 1's weak
        guidance, a parameter of the pretrainer).
    lr, weight_decay : float, default=1e-4, 1e-4
        AdamW settings of Stage 2 (SPEC §10).
    batch_size : int, default=64
        Windows per batch (converted to whole events).
    max_epochs : int, default=300
    patience : int, default=100
        Early stopping on the validation loss (best weights restored).
    val_ratio : float, default=0.2
        Fraction of whole training events held out for validation.
    decision : {"trial", "vote", "last"}, default="trial"
        Trial decision from the window decisions: the mean of the windows'
        log-probabilities, a majority vote, or the last window alone.
    n_history : int, default=4
    window_size : int, optional
        One second at ``sfreq`` by default (see :class:`TLPPretrainer`).
    sfreq : float, optional
    latent_dim : int, default=128
    decoder_dropout : float, default=0.1
        Dropout of the EEG-VID decoder ``C_omega``.
    device : str, default="cpu"
    random_state : int, RandomState or None
    verbose : int, default=1
    callbacks : list, optional
        Extra skorch callbacks for Stage 2.
    module_kwargs : dict, optional

    Attributes
    ----------
    classes_ : ndarray
    pretrainer_ : TLPPretrainer or None
        The fitted Stage 1 (None with ``pretrain=False``).
    module_ : nn.Module
        The fitted Stage 2 network (``TLPDecoder`` or ``WindowClassifier``).
    history_ : skorch.History
        Stage 2 history (Stage 1's is ``pretrainer_.history_``).
    stages_ : list of str
        The stages that ran: ``["stage1", "stage2"]`` or ``["stage2"]``.
    """

    def __init__(
        self,
        module="eegvid",
        *,
        pretrain=True,
        grid_shape: tuple[int, int] | None = None,
        lambda_ce: float = 1.0,
        lambda_coord: float = 0.1,
        lambda_keep: float = 0.03,
        lr: float = 1e-4,
        weight_decay: float = 1e-4,
        batch_size: int = 64,
        max_epochs: int = 300,
        patience: int = 100,
        val_ratio: float = 0.2,
        decision: str = "trial",
        n_history: int = 4,
        window_size: int | None = None,
        sfreq: float | None = None,
        latent_dim: int = 128,
        decoder_dropout: float = 0.1,
        device: str = "cpu",
        random_state=None,
        verbose: int = 1,
        callbacks=None,
        module_kwargs: dict | None = None,
    ):
        self.module = module
        self.pretrain = pretrain
        self.grid_shape = grid_shape
        self.lambda_ce = lambda_ce
        self.lambda_coord = lambda_coord
        self.lambda_keep = lambda_keep
        self.lr = lr
        self.weight_decay = weight_decay
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.patience = patience
        self.val_ratio = val_ratio
        self.decision = decision
        self.n_history = n_history
        self.window_size = window_size
        self.sfreq = sfreq
        self.latent_dim = latent_dim
        self.decoder_dropout = decoder_dropout
        self.device = device
        self.random_state = random_state
        self.verbose = verbose
        self.callbacks = callbacks
        self.module_kwargs = module_kwargs

    # -- Stage 1 ---------------------------------------------------------------
    def _make_pretrainer(self) -> TLPPretrainer | None:
        """The Stage 1 estimator this fit uses (fitted or not), or None."""
        pretrain, frozen = _unwrap_frozen(self.pretrain)
        if pretrain is False or pretrain is None:
            return None
        if pretrain is True:
            return TLPPretrainer(
                self.module,
                n_history=self.n_history,
                window_size=self.window_size,
                sfreq=self.sfreq,
                latent_dim=self.latent_dim,
                batch_size=self.batch_size,
                max_epochs=self.max_epochs,
                patience=self.patience,
                val_ratio=self.val_ratio,
                device=self.device,
                random_state=self.random_state,
                verbose=self.verbose,
                module_kwargs=self.module_kwargs,
            )
        if not isinstance(pretrain, TLPPretrainer):
            raise TypeError(
                "pretrain must be True, False, a TLPPretrainer or a FrozenEstimator of one; "
                f"got {type(pretrain).__name__}."
            )
        if frozen or _is_fitted(pretrain):
            return pretrain
        return clone(pretrain)

    def _uses_tlp_decoder(self, module_spec) -> bool:
        from .nn.backbone import resolve_backbone_class

        cls = type(module_spec) if isinstance(module_spec, torch.nn.Module) else None
        cls = cls or resolve_backbone_class(module_spec)
        return bool(getattr(cls, "provides_latent", False))

    # -- fit ---------------------------------------------------------------------
    def fit(self, X, y):
        """Run Stage 1 (unless disabled or already fitted), then Stage 2.

        Parameters
        ----------
        X : ndarray (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
        y : array-like of shape (n_trials,)
            Labels of any type; at least two classes.

        Returns
        -------
        self : EEGVIDClassifier
        """
        return self._fit(X, y)

    def _fit(self, X, y, init_module=None):
        if self.decision not in DECISIONS:
            raise ValueError(f"decision must be one of {DECISIONS}, got {self.decision!r}.")
        X_in = X
        X = self._validate_fit_input(X)
        y = check_labels(y, len(X), min_classes=2)
        label_encoder = LabelEncoder().fit(y)
        self.classes_ = label_encoder.classes_
        y_enc = label_encoder.transform(y)
        self._check_grid()
        bank, counts = self._windows(X)

        pretrainer = self._make_pretrainer()
        self.stages_ = []
        if pretrainer is not None and not _is_fitted(pretrainer):
            if counts.max() < 2:
                warn_user(
                    "Every trial is a single window, so Stage 1 has no (history, next window) "
                    "pair to learn from; training Stage 2 only."
                )
                pretrainer = None
            else:
                pretrainer.fit(X_in, y)
                self.stages_.append("stage1")
        if pretrainer is not None:
            self._check_pretrainer(pretrainer)
        self.pretrainer_ = pretrainer

        module_spec = pretrainer.module if pretrainer is not None else self.module
        self.tlp_decoder_ = self._uses_tlp_decoder(module_spec)
        with seeded(self.random_state):
            module = self._build_stage2(module_spec, pretrainer)
            if init_module is not None:
                # Calibration warm start: begin from a fitted decoder's weights.
                module.load_state_dict(init_module.state_dict())
            self._fit_stage2(module, bank, counts, y_enc)
        self.stages_.append("stage2")
        return self

    def _check_grid(self):
        if self.grid_shape is None:
            return
        n_rows, n_cols = (int(v) for v in self.grid_shape)
        n_cells = n_rows * n_cols
        classes = self.classes_
        ok = (
            np.issubdtype(classes.dtype, np.integer)
            and len(classes) == n_cells
            and np.array_equal(classes, np.arange(n_cells))
        )
        if not ok:
            raise ValueError(
                f"grid_shape={tuple(self.grid_shape)} has {n_cells} cells, so y must hold the "
                f"integer cells 0..{n_cells - 1}, each at least once; got {len(classes)} classes "
                f"({classes[:5].tolist()}...). Use grid_shape=None for non-grid labels."
            )

    def _check_pretrainer(self, pretrainer: TLPPretrainer):
        if pretrainer.n_chans_ != self.n_chans_ or pretrainer.window_size_ != self.window_size_:
            raise ValueError(
                f"The pretrainer was fitted on {pretrainer.n_chans_} channels x "
                f"{pretrainer.window_size_}-sample windows; this data has {self.n_chans_} x "
                f"{self.window_size_}."
            )

    def _build_stage2(self, module_spec, pretrainer):
        from .nn.backbone import build_backbone
        from .nn.tlp import TLPDecoder, WindowClassifier, load_matching_state

        n_classes = len(self.classes_)
        if self.tlp_decoder_:
            if pretrainer is not None:
                tlp = copy.deepcopy(pretrainer.module_)
                latent_dim = pretrainer.latent_dim
            else:
                template = TLPPretrainer(
                    self.module,
                    n_history=self.n_history,
                    latent_dim=self.latent_dim,
                    module_kwargs=self.module_kwargs,
                )
                template.n_chans_, template.window_size_ = self.n_chans_, self.window_size_
                template.sfreq_, template.ch_names_ = self.sfreq_, self.ch_names_
                tlp = template.build_module(n_classes)
                latent_dim = self.latent_dim
            return TLPDecoder(tlp, n_classes, latent_dim, dropout=self.decoder_dropout)
        backbone = build_backbone(
            module_spec,
            n_chans=self.n_chans_,
            n_outputs=n_classes,
            n_times=self.window_size_,
            sfreq=self.sfreq_,
            chs_info=None,
            module_kwargs=(
                pretrainer.module_kwargs if pretrainer is not None else self.module_kwargs
            ),
        )
        if pretrainer is not None:
            # The Stage 1 body goes back under the ORIGINAL (fresh) head.
            self.not_transferred_ = load_matching_state(
                backbone, pretrainer.module_.encoder.state_dict()
            )
        return WindowClassifier(backbone)

    def _fit_stage2(self, module, bank, counts, y_enc):
        from skorch.helper import predefined_split

        from ._net import ContextNet, make_callbacks
        from .nn.data import EventCollator, EventDataset
        from .nn.objectives import Stage2Criterion

        train_events, val_events = self._split_events(len(counts), stratify=y_enc)
        self.train_events_, self.val_events_ = train_events, val_events
        train_ds = EventDataset(bank, counts, y_enc, events=train_events)
        has_valid = len(val_events) > 0
        valid_ds = EventDataset(bank, counts, y_enc, events=val_events) if has_valid else None
        collate = EventCollator(self.n_history, include_last=True)
        terms = ["ce", "acc"]
        if self.grid_shape is not None:
            terms.append("coord")
        if self.tlp_decoder_:
            terms.append("keep")
        net = ContextNet(
            module=module,
            criterion=Stage2Criterion,
            criterion__lambda_ce=self.lambda_ce,
            criterion__lambda_coord=self.lambda_coord,
            criterion__lambda_keep=self.lambda_keep,
            criterion__grid_shape=self.grid_shape,
            optimizer=torch.optim.AdamW,
            lr=self.lr,
            optimizer__weight_decay=self.weight_decay,
            batch_size=self._events_per_batch(counts[train_events]),
            max_epochs=self.max_epochs,
            train_split=predefined_split(valid_ds) if has_valid else None,
            iterator_train__shuffle=True,
            iterator_train__collate_fn=collate,
            iterator_valid__collate_fn=collate,
            callbacks=make_callbacks(
                terms,
                patience=self.patience,
                has_valid=has_valid,
                decay=(self.pretrainer_.ema_decay if self.pretrainer_ is not None else 0.995)
                if self.tlp_decoder_
                else None,
                extra=self.callbacks,
            ),
            device=self.device,
            verbose=self.verbose,
        )
        net.fit(train_ds, y=None)
        self.module_ = net.module_
        self.history_ = net.history

    # -- window-level decisions ----------------------------------------------------
    def decision_function_windows(self, X) -> np.ndarray:
        """Logits of every 1-s window (windows in trial order).

        Returns
        -------
        ndarray of shape (n_windows_total, n_classes)
        """
        return self._predict_windows(X, ["logits"])[0]["logits"].astype(np.float64)

    def predict_proba_windows(self, X) -> np.ndarray:
        """Class probabilities of every window (the study's level)."""
        return softmax(self.decision_function_windows(X), axis=1)

    def predict_windows(self, X) -> np.ndarray:
        """Predicted label of every window."""
        scores = self.decision_function_windows(X)  # raises NotFittedError before classes_
        return self.classes_[scores.argmax(axis=1)]

    # -- trial-level decisions -------------------------------------------------------
    def _trial_scores(self, X) -> np.ndarray:
        out, counts = self._predict_windows(X, ["logits"])
        logp = log_softmax(out["logits"].astype(np.float64), axis=1)
        index = np.repeat(np.arange(len(counts)), counts)
        if self.decision == "last":
            return logp[np.cumsum(counts) - 1]
        if self.decision == "vote":
            votes = np.zeros((len(counts), logp.shape[1]))
            np.add.at(votes, (index, logp.argmax(1)), 1.0)
            return votes / counts[:, None]
        sums = np.zeros((len(counts), logp.shape[1]))
        np.add.at(sums, index, logp)
        return sums / counts[:, None]

    def decision_function(self, X) -> np.ndarray:
        """Trial scores from the window decisions, as set by ``decision``.

        ``"trial"``: the mean over the trial's windows of the log-probabilities;
        ``"vote"``: the fraction of windows voting for each class;
        ``"last"``: the log-probabilities of the trial's last window.

        Returns
        -------
        ndarray of shape (n_trials, n_classes), or (n_trials,) with two classes
            As in scikit-learn, a binary problem gives one score per trial,
            positive for ``classes_[1]`` (the difference of the two scores).
        """
        scores = self._trial_scores(X)
        if scores.shape[1] == 2:
            return scores[:, 1] - scores[:, 0]
        return scores

    def predict_proba(self, X) -> np.ndarray:
        """Trial class probabilities (normalised trial scores)."""
        scores = self._trial_scores(X)
        if self.decision == "vote":
            return scores
        return softmax(scores, axis=1)

    def predict(self, X) -> np.ndarray:
        """Trial labels."""
        scores = self._trial_scores(X)  # raises NotFittedError before classes_
        return self.classes_[np.argmax(scores, axis=1)]

    # -- scores ----------------------------------------------------------------------
    def _encode_true(self, y, n: int) -> np.ndarray:
        y = np.asarray(y)
        if len(y) != n:
            raise ValueError(f"X has {n} trials but y has {len(y)} labels.")
        unseen = np.setdiff1d(np.unique(y), self.classes_)
        if len(unseen):
            raise ValueError(
                f"y holds labels not seen in fit: {unseen[:5].tolist()}; known classes are "
                f"{self.classes_.tolist()[:10]}."
            )
        return np.searchsorted(self.classes_, y)

    def score(self, X, y, sample_weight=None) -> float:
        """Trial accuracy."""
        pred = self._trial_scores(X).argmax(1)
        true = self._encode_true(y, len(pred))
        return float(np.average(pred == true, weights=sample_weight))

    def score_windows(self, X, y) -> float:
        """Window accuracy (each window carries its trial's label; SPEC §9)."""
        return self.top_k_score(X, y, k=1, level="window")

    def top_k_score(self, X, y, k: int = 5, level: str = "window") -> float:
        """Top-k accuracy at window or trial level (Top-1/Top-5 for 48 cells)."""
        if level == "window":
            out, counts = self._predict_windows(X, ["logits"])
            scores = out["logits"]
            true = np.repeat(self._encode_true(y, len(counts)), counts)
        elif level == "trial":
            scores = self._trial_scores(X)
            true = self._encode_true(y, len(scores))
        else:
            raise ValueError(f"level must be 'window' or 'trial', got {level!r}.")
        k = min(int(k), scores.shape[1])
        top = np.argsort(-scores, axis=1)[:, :k]
        return float(np.mean(np.any(top == true[:, None], axis=1)))

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        tags.input_tags.two_d_array = False
        return tags


def calibrate(decoder: EEGVIDClassifier, X_cal, y_cal, *, warm_start: bool = True, **params):
    """Adapt a fitted decoder to a new user with Stage 2 only (SPEC §8).

    Stage 1 is not re-run: the decoder's fitted pretrainer is reused as is,
    and, with ``warm_start``, Stage 2 starts from the decoder's fine-tuned
    weights instead of the Stage 1 ones.

    Parameters
    ----------
    decoder : EEGVIDClassifier
        A fitted decoder (e.g. trained on other users).
    X_cal, y_cal : trials and labels
        The new user's calibration data (the study: 48 trials of 10 s).
    warm_start : bool, default=True
    **params
        Overrides of the decoder's parameters for the calibration fit
        (e.g. ``max_epochs``).

    Returns
    -------
    EEGVIDClassifier
        A new fitted decoder; the input decoder is unchanged.
    """
    from sklearn.frozen import FrozenEstimator

    check_is_fitted(decoder, "module_")
    new = clone(decoder)
    new.set_params(**params)
    if decoder.pretrainer_ is not None:
        new.set_params(pretrain=FrozenEstimator(decoder.pretrainer_))
    return new._fit(X_cal, y_cal, init_module=decoder.module_ if warm_start else None)
