"""Stage 1: task-guided latent prediction as a scikit-learn transformer (method §5, §7)."""

from __future__ import annotations

import numpy as np
import torch
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from ._base import ContextEstimatorMixin, seeded
from ._params import check_pretrainer_params, check_stage1_data
from ._prepared import PreparedTrials
from .braindecode_data import labels_from_dataset
from .labels import UNLABELED, encode_partial_labels
from .nn.heads import HEADS, head_kwargs
from .nn.objectives import STAGE1_TERMS, UNLABELED_TERMS

__all__ = ["STAGE1_TERMS", "TLPPretrainer"]

#: Checkpoint-selection rules (see ``selection``).
SELECTIONS = ("score", "loss")


class TLPPretrainer(ContextEstimatorMixin, TransformerMixin, BaseEstimator):
    """Task-guided latent predictive pretraining of any braindecode backbone.

    Each trial is one event, cut into non-overlapping windows of
    ``window_size`` samples. An encoder (the backbone with its classifier
    head replaced by a latent adaptation layer) embeds each window; an
    intent Transformer summarises the last ``n_history`` latents into an
    intention vector ``c_t`` and weak class logits; a predictor forecasts
    the latent of the NEXT window, whose target comes from an EMA copy of
    the encoder under stop-gradient (method §5)::

        L = lambda_latent * MSE + lambda_cos * (1 - cos)
            + lambda_var * V + lambda_cov * R + lambda_cls * CE

    The raw error drifts with the EMA target's growing scale, so the raw
    validation loss picks an early epoch; early stopping watches a
    scale-free score instead (``selection``). Normalised targets and
    anti-collapse terms exist (``target_norm``, ``lambda_var``,
    ``lambda_cov``), off by default. The usage guide gives the measurements
    behind both choices ("What Stage 1 optimises, and which epoch it keeps").

    Parameters
    ----------
    module : str, class or nn.Module, default="eegvid"
        The backbone: ``"eegvid"`` (:class:`~skeegvid.nn.encoder.EEGVIDEncoder`),
        a braindecode model class, its name (``"EEGNetv4"`` maps to braindecode's
        ``EEGNet``; short names ``"eegnet"``, ``"deep4"``, ``"shallow"``,
        ``"conformer"``), or an instance (deep-copied, never modified).
        ``n_chans``, ``n_times`` (the window length), ``n_outputs`` and, when
        known, ``sfreq`` / ``chs_info`` are inferred from the data.
    n_history : int, default=4
        History length K.
    window_size : int, optional
        Samples per window; by default one second at ``sfreq`` when the
        sampling rate is known (``mne.Epochs`` input or the ``sfreq``
        parameter), else 250 samples (1 s at BCI IV's 250 Hz).
    sfreq : float, optional
        Sampling rate of array input (Epochs carry their own). Without it (and
        without ``window_size``) windows are 250 samples and a warning says so.
    scaling : {"global", "channel"} or None, default="global"
        Input standardisation inside the estimator: ``"global"`` subtracts each
        channel's mean and divides by one standard deviation pooled over the
        channels (a change of units that keeps their relative amplitudes);
        ``"channel"`` divides each channel by its own. Both are measured in
        ``fit`` on the training windows only (not the validation events) and
        applied unchanged at predict time, so Volts (``mne.Epochs``) and
        microvolts give the same model. ``None`` feeds the data as is (and
        warns when its amplitudes look like Volts).
    latent_dim : int, default=128
        Width ``d`` of the latent states.
    predictor : {"rope", "lstm", "gru", "transformer"}, default="rope"
        The latent predictor (method §5; the others are the ablation).
    lambda_latent, lambda_cos, lambda_cls : float, default=1.0, 0.1, 0.1
        Loss weights; ``lambda_cls=0`` is latent-only prediction and the only
        setting that accepts ``y=None``; ``lambda_latent=lambda_cos=0`` is
        CE-only Stage 1 (the control that tells whether latent prediction
        adds anything to the label guidance).
    target_norm : {"layer"} or None, default=None
        ``"layer"`` normalises each EMA target over its features (as I-JEPA
        does), so the target's scale cannot drift; None uses raw targets
        (the study).
    lambda_var, lambda_cov : float, default=0.0, 0.0
        Anti-collapse terms on the current windows' online latents: VICReg's
        variance hinge (batch std >= 1 per dimension) and the mean squared
        correlation between dimensions.
    selection : {"score", "loss"}, default="score"
        What early stopping watches: ``valid_selection``, the objective with
        the scale-free ``latent_nmse`` (error / target batch variance) for the
        raw MSE, comparable across epochs and high for collapsed targets; or
        the raw ``valid_loss``.
    heads : {"auto", "full", "light"}, default="auto"
        Size of the intent Transformer and the predictor: two layers each
        (``"full"``, the EEG-VID stack) or one (``"light"``, the study's light
        heads of the TLP variants); ``"auto"`` picks by backbone (see
        :mod:`skeegvid.nn.heads`). ``intent_kwargs`` / ``predictor_kwargs``
        override either.
    ema_decay : float, default=0.995
        Decay of the EMA target encoder, updated after every optimiser step.
    lr, weight_decay : float, default=3e-4, 1e-4
        AdamW settings (method §10).
    batch_size : int, default=64
        Contexts per batch (a batch holds whole events, so this is converted
        to the nearest number of events).
    max_epochs : int, default=300
        Epoch cap (the study allowed up to 10,000 on a GPU).
    patience : int, default=100
        Early stopping on the selection score (``selection``); the best
        epoch's weights are restored at the end, and ``selected_epoch_`` says
        which.
    val_ratio : float, default=0.2
        Fraction of whole events held out for validation (stratified by label
        when labels are given). 0 disables validation and early stopping.
    device : str, default="cpu"
        Torch device; ``"cuda"`` trains on the GPU (skorch moves the data).
    random_state : int, RandomState or None
        Seeds the split, the weight initialisation and the shuffling.
    verbose : int, default=1
        skorch's epoch log; 0 is silent.
    callbacks : list of skorch callbacks, optional
        Extra callbacks (e.g. ``skorch.callbacks.Checkpoint``).
    module_kwargs : dict, optional
        Extra arguments of the backbone's constructor.
    intent_kwargs, predictor_kwargs : dict, optional
        Extra arguments of the intent branch and the predictor.

    Attributes
    ----------
    module_ : TLPModule
        The fitted stack; ``encoder_`` (online backbone + latent adaptation
        layer), ``target_encoder_`` (EMA copy), ``intent_`` and ``predictor_``
        are views of its parts.
    history_ : skorch.History
        Per epoch: ``train_loss``, ``valid_loss``, every term
        (``train_latent_mse``, ``train_latent_cos``, ``train_latent_var``,
        ``train_latent_cov``, ``train_cls``, …), the selection score
        ``valid_selection`` and the latent diagnostics: ``*_latent_nmse``
        (the MSE divided by the target's variance, comparable across
        epochs, unlike the raw MSE whose scale drifts with the EMA target),
        ``*_online_var`` / ``*_target_var`` and
        ``*_online_pr`` / ``*_target_pr`` (participation ratios; near 1 means
        the latents collapsed).
    selected_epoch_ : int
        The epoch whose weights ``module_`` holds (the best ``valid_selection``
        — or ``valid_loss`` with ``selection="loss"`` — when early stopping
        restored it, else the last epoch).
    n_epochs_ : int
        Epochs run.
    classes_ : ndarray
        Labels seen in ``fit``, never the unlabelled marker (empty without labels).
    n_chans_, window_size_, sfreq_ : int, int, float or None
    input_center_, input_scale_ : ndarray of shape (n_chans,)
        The fitted input scaling (zeros and ones with ``scaling=None``).
    input_level_ : float
        Typical scaled training amplitude; transform warns for input far from it.
    backbone_class_ : type
        The resolved backbone class.

    Notes
    -----
    ``transform`` returns, per trial, the mean over the trial's windows of
    the decoder features ``u_t = [S_t, c_t, w_t]`` (method §6), a vector of
    ``3 * latent_dim``; ``transform_windows`` returns them per window. So
    ``Pipeline([make_preprocessing(sfreq), TLPPretrainer(EEGNetv4),
    LogisticRegression()])`` is a linear-probe classifier.
    """

    def __init__(
        self,
        module="eegvid",
        *,
        n_history: int = 4,
        window_size: int | None = None,
        sfreq: float | None = None,
        scaling: str | None = "global",
        latent_dim: int = 128,
        predictor: str = "rope",
        lambda_latent: float = 1.0,
        lambda_cos: float = 0.1,
        lambda_cls: float = 0.1,
        target_norm: str | None = None,
        lambda_var: float = 0.0,
        lambda_cov: float = 0.0,
        selection: str = "score",
        heads: str = "auto",
        ema_decay: float = 0.995,
        lr: float = 3e-4,
        weight_decay: float = 1e-4,
        batch_size: int = 64,
        max_epochs: int = 300,
        patience: int = 100,
        val_ratio: float = 0.2,
        device: str = "cpu",
        random_state=None,
        verbose: int = 1,
        callbacks=None,
        module_kwargs: dict | None = None,
        intent_kwargs: dict | None = None,
        predictor_kwargs: dict | None = None,
    ):
        self.module = module
        self.n_history = n_history
        self.window_size = window_size
        self.sfreq = sfreq
        self.scaling = scaling
        self.latent_dim = latent_dim
        self.predictor = predictor
        self.lambda_latent = lambda_latent
        self.lambda_cos = lambda_cos
        self.lambda_cls = lambda_cls
        self.target_norm = target_norm
        self.lambda_var = lambda_var
        self.lambda_cov = lambda_cov
        self.selection = selection
        self.heads = heads
        self.ema_decay = ema_decay
        self.lr = lr
        self.weight_decay = weight_decay
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.patience = patience
        self.val_ratio = val_ratio
        self.device = device
        self.random_state = random_state
        self.verbose = verbose
        self.callbacks = callbacks
        self.module_kwargs = module_kwargs
        self.intent_kwargs = intent_kwargs
        self.predictor_kwargs = predictor_kwargs

    # -- fitted views ------------------------------------------------------------
    def _part(self, name: str):
        check_is_fitted(self, "module_")
        return getattr(self.module_, name)

    encoder_ = property(
        lambda self: self._part("encoder"),
        doc="Online encoder: the backbone with its latent adaptation layer.",
    )
    target_encoder_ = property(
        lambda self: self._part("target_encoder"),
        doc="EMA copy of the encoder (the source of the Stage 1 targets).",
    )
    intent_ = property(lambda self: self._part("intent"), doc="Intent branch ``G_psi``.")
    predictor_ = property(lambda self: self._part("predictor"), doc="Latent predictor ``W_phi``.")

    # -- building ----------------------------------------------------------------
    def build_module(self, n_outputs: int | None):
        """Build the (unfitted) Stage 1 stack for the data seen in ``fit``.

        Parameters
        ----------
        n_outputs : int or None
            Classes of the weak guidance head (None: no labels, no head).

        Returns
        -------
        TLPModule
        """
        from .nn.backbone import attach_latent_adapter, build_backbone, resolve_backbone_class
        from .nn.intent import IntentTransformer
        from .nn.predictors import make_predictor
        from .nn.tlp import TLPModule

        if not isinstance(self.module, torch.nn.Module):
            self.backbone_class_ = resolve_backbone_class(self.module)
        else:
            self.backbone_class_ = type(self.module)
        backbone = build_backbone(
            self.module,
            n_chans=self.n_chans_,
            n_outputs=max(int(n_outputs or 2), 2),
            n_times=self.window_size_,
            sfreq=self.sfreq_,
            chs_info=_chs_info(self.ch_names_),
            module_kwargs=self.module_kwargs,
        )
        encoder, _ = attach_latent_adapter(
            backbone, self.latent_dim, n_chans=self.n_chans_, n_times=self.window_size_
        )
        intent_kwargs, predictor_kwargs = head_kwargs(
            self.heads,
            backbone_class=self.backbone_class_,
            latent_dim=self.latent_dim,
            predictor=self.predictor,
            intent_kwargs=self.intent_kwargs,
            predictor_kwargs=self.predictor_kwargs,
        )
        intent = IntentTransformer(self.latent_dim, n_outputs, self.n_history, **intent_kwargs)
        predictor = make_predictor(
            self.predictor, self.latent_dim, self.n_history, **predictor_kwargs
        )
        return TLPModule(encoder, intent, predictor, target_norm=self.target_norm)

    # -- fit -----------------------------------------------------------------------
    def fit(self, X, y=None):
        """Pretrain on trials.

        Parameters
        ----------
        X : ndarray (n_trials, n_chans, n_times), list of 2-D arrays, mne.Epochs or dataset
            Trials; each is one event. Lists hold variable-length trials (a braindecode
            dataset: see :mod:`skeegvid.braindecode_data`).
        y : array-like of shape (n_trials,), optional
            Labels of any type (default: a braindecode dataset's targets). ``-1`` (``None`` in an
            object array, see :mod:`skeegvid.labels`) marks an unlabelled
            trial: it feeds the latent terms only, never the validation split
            or the input scaling. Some labels are needed unless ``lambda_cls == 0``.

        Returns
        -------
        self : TLPPretrainer
        """
        self._check_params()
        y = labels_from_dataset(X, y, required=bool(self.lambda_cls), estimator=type(self).__name__)
        X, info = self._validate_fit_input(X)
        if y is None:
            classes, y_enc = np.array([]), np.full(len(X), UNLABELED)
        else:
            classes, y_enc = encode_partial_labels(y, len(X))
        # On its own, Stage 1 draws its own split (an EEGVIDClassifier hands it its own).
        return self._train(self._prepare(X, info, classes, y_enc, self.random_state))

    def _fit_prepared(self, data: PreparedTrials) -> TLPPretrainer:
        """Fit on the trials an :class:`~skeegvid.EEGVIDClassifier` prepared (the handoff).

        The windows, labels, split, input scaling and seed are the
        classifier's (:class:`~skeegvid._prepared.PreparedTrials`); nothing is
        re-derived, so both stages validate on the same trials.
        """
        self._check_params()
        # The classifier warned already; its window_size and sfreq are ours (shared).
        self._adopt_input_info(data.info, warn=False)
        return self._train(data)

    def _train(self, data: PreparedTrials) -> TLPPretrainer:
        from functools import partial

        from .nn.objectives import Stage1Criterion

        self.classes_, counts = data.classes, data.counts
        check_stage1_data(self, counts)
        n_outputs = len(self.classes_) or None
        self._adopt_scaling(data)
        # Events of one window give no Stage 1 sample: leave them out.
        train_events = data.train_events[counts[data.train_events] >= 2]
        val_events = data.val_events[counts[data.val_events] >= 2]
        weights = dict(
            lambda_latent=self.lambda_latent,
            lambda_cos=self.lambda_cos,
            lambda_cls=self.lambda_cls,
            lambda_var=self.lambda_var,
            lambda_cov=self.lambda_cov,
        )
        # The score is always recorded; ``selection`` says what early stopping watches.
        score = partial(Stage1Criterion.selection_score, Stage1Criterion(**weights))
        monitor = "valid_selection" if self.selection == "score" else "valid_loss"
        with seeded(data.seed):
            module = self.build_module(n_outputs)
            self._train_net(
                module,
                Stage1Criterion,
                data.bank,
                counts,
                data.y_enc,
                train_events,
                val_events,
                include_last=False,
                terms=STAGE1_TERMS if n_outputs else UNLABELED_TERMS,
                ema_decay=self.ema_decay,
                batch_counts=counts[train_events] - 1,
                selection=score,
                monitor=monitor,
                **weights,
            )
        self.n_outputs_ = n_outputs
        return self

    def _rebuild_module(self):
        """An unfitted network of the fitted shape (for :func:`skeegvid.load`)."""
        return self.build_module(self.n_outputs_)

    def _check_params(self):
        check_pretrainer_params(self, selections=SELECTIONS, heads=HEADS)

    # -- transform ---------------------------------------------------------------
    def transform_windows(self, X) -> np.ndarray:
        """Decoder features ``[S_t, c_t, w_t]`` of every window.

        Parameters
        ----------
        X : ndarray (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials with the fitted channels and sampling rate.

        Returns
        -------
        ndarray of shape (n_windows_total, 3 * latent_dim)
            Windows in trial order (see :meth:`window_trial_index`).
        """
        return self._window_features(X)[0]

    def _window_features(self, X) -> tuple[np.ndarray, np.ndarray]:
        out, counts = self._predict_windows(X, ["s_current", "c", "w"])
        return np.concatenate([out["s_current"], out["c"], out["w"]], axis=1), counts

    def transform(self, X) -> np.ndarray:
        """Per-trial features: the mean over its windows of ``[S_t, c_t, w_t]``.

        Parameters
        ----------
        X : ndarray (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials with the fitted channels and sampling rate.

        Returns
        -------
        ndarray of shape (n_trials, 3 * latent_dim)
        """
        feats, counts = self._window_features(X)
        index = np.repeat(np.arange(len(counts)), counts)
        sums = np.zeros((len(counts), feats.shape[1]), dtype=np.float64)
        np.add.at(sums, index, feats)
        return (sums / counts[:, None]).astype(np.float32)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        tags.input_tags.two_d_array = False
        tags.target_tags.required = False
        tags.non_deterministic = False
        return tags


def _chs_info(ch_names):
    if not ch_names:
        return None
    return [{"ch_name": name} for name in ch_names]
