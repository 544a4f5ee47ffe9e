"""Stage 2: supervised decoding over the pretrained stack (method §6, §7)."""

from __future__ import annotations

import copy

import numpy as np
import torch
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.utils.validation import check_is_fitted

from ._base import ContextEstimatorMixin, seeded, warn_user
from ._prepared import resolve_seed
from ._stage1 import check_fitted_pretrainer, default_pretrainer, is_fitted, make_pretrainer
from ._transfer import check_reset_parts, reinitialise_parts
from .braindecode_data import labels_from_dataset
from .decisions import DECISIONS, WindowDecisionMixin
from .labels import encode_partial_labels
from .scaling import check_scaling

__all__ = ["DECISIONS", "EEGVIDClassifier", "calibrate"]


class EEGVIDClassifier(WindowDecisionMixin, ContextEstimatorMixin, ClassifierMixin, BaseEstimator):
    """EEG-VID decoder: Stage 1 pretraining, then supervised fine-tuning.

    With the EEG-VID encoder (``module="eegvid"``), Stage 2 keeps the
    Stage 1 encoder, intent branch and predictor and trains a classifier on
    ``u_t = [S_t, c_t, w_t]`` with ``lambda_ce * CE + lambda_coord * L_coord
    + lambda_keep * L_keep`` (method §6). ``pretrain=False`` is plain
    supervised training of the same architecture: no Stage 1, no keep term
    and no EMA target (the study's "w/o Stage 1", which omits predictive
    training). With any other braindecode backbone
    (the "TLP-" variants, method §7), the pretrained backbone goes back under
    its ORIGINAL classifier head and is fine-tuned per window with the same
    policy as the plain backbone, so ``EEGVIDClassifier("EEGNetv4",
    pretrain=False)`` is the matched plain baseline of
    ``EEGVIDClassifier("EEGNetv4")`` (TLP-EEGNet).

    Parameters
    ----------
    module : str, class or nn.Module, default="eegvid"
        The backbone (see :class:`TLPPretrainer`).
    pretrain : bool or TLPPretrainer, default=True
        ``True`` runs Stage 1 with a default :class:`TLPPretrainer` that takes
        this estimator's ``module``, ``latent_dim``, ``batch_size``,
        ``max_epochs``, ``patience``, ``device``, ``verbose`` and
        ``module_kwargs``; ``False`` is the single-stage baseline (same
        architecture, no Stage 1); an unfitted ``TLPPretrainer`` is cloned and
        fitted in ``fit`` (its parameters are reachable as
        ``pretrain__lambda_cls`` for grid search); a fitted one is used as is
        (Stage 2 only, e.g. to calibrate a new user, method §8).
        ``sklearn.frozen.FrozenEstimator(fitted)`` keeps a fitted pretrainer
        fitted through ``clone``. Both stages of one fit share one window
        bank, labels, validation split, input scaling and seed, so Stage 1
        always runs with this estimator's ``window_size``, ``sfreq``,
        ``n_history``, ``scaling``, ``val_ratio`` and ``random_state``: an
        unfitted pretrainer that leaves them at their defaults takes this
        estimator's, one that sets another value raises a ValueError.
    grid_shape : (int, int), optional
        ``(N, M)`` grid whose cells are the classes (row ``i // M``, column
        ``i % M``); turns the coordinate loss on. Classes must then be the
        integers ``0 .. N*M - 1``.
    lambda_ce, lambda_coord, lambda_keep : float, default=1.0, 0.1, 0.03
        Stage 2 loss weights (``lambda_cls`` always means Stage 1's weak
        guidance, a parameter of the pretrainer).
    lr, weight_decay : float, default=1e-4, 1e-4
        AdamW settings of Stage 2 (method §10).
    batch_size : int, default=64
        Windows per batch (converted to whole events).
    max_epochs, patience : int, default=300, 100
        Epoch cap of each stage (the study allowed up to 10,000 on a GPU), and
        early stopping on the validation loss (best weights restored).
    val_ratio : float, default=0.2
        Fraction of whole training events held out for validation.
    decision : {"trial", "vote", "last"}, default="trial"
        Trial decision from the window decisions: the mean of the windows'
        log-probabilities, a majority vote, or the last window alone.
    n_history : int, default=4
        History length K: a decision sees its window and the ``K - 1`` before.
    window_size : int, optional
        One second at ``sfreq`` by default (see :class:`TLPPretrainer`).
    sfreq : float, optional
        Sampling rate of array input (Epochs carry their own); sets the 1-s window.
    scaling : {"global", "channel"} or None, default="global"
        Input standardisation fitted on the training windows (see
        :class:`TLPPretrainer`); Volts and microvolts give the same model.
    latent_dim : int, default=128
        Width ``d`` of the latent states.
    decoder_dropout : float, default=0.1
        Dropout of the EEG-VID decoder ``C_omega``.
    pretrained_lr_scale : float, default=1.0
        Stage 2 learning rate of the parts Stage 1 trained, as a fraction of
        ``lr`` (discriminative fine-tuning); the fresh decoder or head keeps
        ``lr``. ``1.0`` is one rate for all, as in the paper. Without Stage 1
        nothing is pretrained and this has no effect.
    reset_parts : tuple of {"intent", "predictor"}, default=()
        Parts of the Stage 1 stack that Stage 2 starts afresh (newly
        initialised, at the full ``lr``) instead of from their Stage 1
        weights; the encoder always transfers. ``("intent",)`` drops an
        intent branch that memorised the training labels in Stage 1 and keeps
        what the encoder learned. ``()`` transfers the whole stack, as in the
        paper. Only the EEG-VID decoder keeps the intent branch and predictor,
        so with a "TLP-" backbone, or without Stage 1, this has no effect.
    history_dropout : float, default=0.0
        Stage 2: probability that a training context's history is replaced by
        its current window repeated, so the decoder also learns to decide a
        window alone. ``0.0`` trains on full histories, as in the paper.
    device : str, default="cpu"
        Torch device of both stages, e.g. ``"cuda"``.
    random_state : int, RandomState or None
        Seeds the split and both stages' initialisation and shuffling. One
        integer is drawn from it at the start of ``fit`` (an integer is used
        as is), so with ``None`` the two stages still share one split.
    verbose : int, default=1
        ``1`` prints a short epoch table per stage (colour on a terminal only).
    callbacks : list, optional
        Extra skorch callbacks for Stage 2.
    module_kwargs : dict, optional
        Extra arguments of the backbone's constructor (e.g. ``emb_dim``).

    Attributes
    ----------
    classes_ : ndarray
    pretrainer_ : TLPPretrainer or None
        The fitted Stage 1 (None with ``pretrain=False``).
    module_ : nn.Module
        The fitted Stage 2 network (``TLPDecoder`` or ``WindowClassifier``).
    history_ : skorch.History
        Stage 2 history (Stage 1's is ``pretrainer_.history_``).
    selected_epoch_, n_epochs_ : int
        The Stage 2 epoch whose weights ``module_`` holds, and the epochs run
        (Stage 1's are on ``pretrainer_``).
    input_center_, input_scale_ : ndarray of shape (n_chans,)
        The fitted input scaling.
    input_level_ : float
        Typical amplitude of the scaled training windows: predict warns when its
        input is orders of magnitude off (:func:`skeegvid.scaling.check_amplitudes`).
    stages_ : list of str
        The stages that ran: ``["stage1", "stage2"]`` or ``["stage2"]``.

    References
    ----------
    .. [1] Task-guided latent predictive pretraining for EEG decoding and assistive
       target selection (the EEG-VID study); restated on the method page of the
       documentation, method §6 and §7.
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
        scaling: str | None = "global",
        latent_dim: int = 128,
        decoder_dropout: float = 0.1,
        pretrained_lr_scale: float = 1.0,
        reset_parts: tuple[str, ...] = (),
        history_dropout: float = 0.0,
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
        self.scaling = scaling
        self.latent_dim = latent_dim
        self.decoder_dropout = decoder_dropout
        self.pretrained_lr_scale = pretrained_lr_scale
        self.reset_parts = reset_parts
        self.history_dropout = history_dropout
        self.device = device
        self.random_state = random_state
        self.verbose = verbose
        self.callbacks = callbacks
        self.module_kwargs = module_kwargs

    # -- Stage 1 ---------------------------------------------------------------
    def _uses_tlp_decoder(self, module_spec) -> bool:
        from .nn.backbone import resolve_backbone_class

        cls = type(module_spec) if isinstance(module_spec, torch.nn.Module) else None
        cls = cls or resolve_backbone_class(module_spec)
        return bool(getattr(cls, "provides_latent", False))

    # -- fit ---------------------------------------------------------------------
    def fit(self, X, y=None):
        """Run Stage 1 (unless disabled or already fitted), then Stage 2.

        Parameters
        ----------
        X : ndarray (n_trials, n_chans, n_times), list of 2-D arrays, mne.Epochs or dataset
            Training trials (variable lengths allowed), in any unit. A braindecode
            dataset of windows gives its trials, rate and channels (see
            :mod:`skeegvid.braindecode_data`).
        y : array-like of shape (n_trials,), optional
            Labels of any type; at least two classes. ``-1`` (``None`` in an
            object array, see :mod:`skeegvid.labels`) marks an unlabelled
            trial: Stage 1 learns from it (latent terms only), Stage 2, the
            validation split and the input scaling never see it. Required,
            except with a braindecode dataset, whose targets are the default.

        Returns
        -------
        self : EEGVIDClassifier
        """
        return self._fit(X, y)

    def _fit(self, X, y, init_module=None):
        if self.decision not in DECISIONS:
            raise ValueError(f"decision must be one of {DECISIONS}, got {self.decision!r}.")
        check_reset_parts(self.reset_parts)
        if not 0.0 <= float(self.history_dropout) < 1.0:
            raise ValueError(f"history_dropout must be in [0, 1), got {self.history_dropout!r}.")
        check_scaling(self.scaling)
        y = labels_from_dataset(X, y, estimator=type(self).__name__)
        X, info = self._validate_fit_input(X)
        self.classes_, y_enc = encode_partial_labels(y, len(X), min_classes=2)
        self._check_grid()
        # Randomness is resolved once: the split, Stage 1 and Stage 2 all derive from
        # this seed, so random_state=None still gives both stages one split.
        seed = resolve_seed(self.random_state)
        data = self._prepare(X, info, self.classes_, y_enc, seed)
        self._adopt_scaling(data)
        n_unlabeled = int(np.sum(y_enc < 0))
        pretrainer = make_pretrainer(self)
        if n_unlabeled and (pretrainer is None or is_fitted(pretrainer)):
            warn_user(
                f"{n_unlabeled} unlabelled trial(s) are unused: only Stage 1 learns from "
                "unlabelled trials, and this fit runs no Stage 1."
            )
        self.stages_ = []
        if pretrainer is not None and not is_fitted(pretrainer):
            if data.counts.max() < 2:
                warn_user(
                    "Every trial is a single window, so Stage 1 has no (history, next window) "
                    "pair to learn from; training Stage 2 only."
                )
                pretrainer = None
            else:
                # The handoff: Stage 1 trains on this fit's windows, labels, split and scaling.
                pretrainer._fit_prepared(data)
                self.stages_.append("stage1")
        if pretrainer is not None:
            check_fitted_pretrainer(self, pretrainer)
        self.pretrainer_ = pretrainer

        module_spec = pretrainer.module if pretrainer is not None else self.module
        self.tlp_decoder_ = self._uses_tlp_decoder(module_spec)
        with seeded(seed):
            module = self._build_stage2(module_spec, pretrainer)
            if init_module is not None:
                # Calibration warm start: begin from a fitted decoder's weights.
                module.load_state_dict(init_module.state_dict())
            train = data.train_events[y_enc[data.train_events] >= 0]  # Stage 2 needs labels
            self._fit_stage2(module, data.bank, data.counts, y_enc, train, data.val_events)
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

    def _build_stage2(self, module_spec, pretrainer):
        from .nn.backbone import build_backbone
        from .nn.tlp import TLPDecoder, WindowClassifier, load_matching_state

        n_classes = len(self.classes_)
        if self.tlp_decoder_:
            if pretrainer is not None:
                tlp = copy.deepcopy(pretrainer.module_)
                latent_dim = pretrainer.latent_dim
                reinitialise_parts(tlp, pretrainer, check_reset_parts(self.reset_parts))
            else:
                # The same stack as pretrain=True would build, left untrained.
                template = default_pretrainer(self)
                template._copy_input_info(self)
                tlp = template.build_module(n_classes)
                latent_dim = self.latent_dim
            # Without Stage 1 the decoder is trained with supervision only: no
            # keep term, no EMA target (the study's "w/o Stage 1" arm).
            return TLPDecoder(
                tlp,
                n_classes,
                latent_dim,
                dropout=self.decoder_dropout,
                keep=pretrainer is not None,
            )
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

    def _fit_stage2(self, module, bank, counts, y_enc, train_events, val_events):
        from .nn.objectives import Stage2Criterion

        terms = ["ce", "acc"]
        if self.grid_shape is not None:
            terms.append("coord")
        ema_decay = None
        if self.tlp_decoder_ and self.pretrainer_ is not None:
            # The keep term and the EMA target exist only after Stage 1.
            terms.append("keep")
            ema_decay = self.pretrainer_.ema_decay
        self._train_net(
            module,
            Stage2Criterion,
            bank,
            counts,
            y_enc,
            train_events,
            val_events,
            include_last=True,
            terms=terms,
            ema_decay=ema_decay,
            batch_counts=counts[train_events],
            param_groups=self._pretrained_groups(module),
            history_dropout=self.history_dropout,
            lambda_ce=self.lambda_ce,
            lambda_coord=self.lambda_coord,
            lambda_keep=self.lambda_keep,
            grid_shape=self.grid_shape,
        )

    def _pretrained_groups(self, module) -> list | None:
        """skorch ``param_groups`` giving the Stage 1 parameters their own rate."""
        scale = float(self.pretrained_lr_scale)
        if not scale > 0:
            raise ValueError(f"pretrained_lr_scale must be positive, got {scale}.")
        if scale == 1.0 or self.pretrainer_ is None:
            return None
        scaled = {"lr": self.lr * scale}
        if self.tlp_decoder_:
            # the first matching pattern wins: re-initialised parts keep lr
            reset = check_reset_parts(self.reset_parts)
            fresh = [(f"tlp.{part}.*", {"lr": self.lr}) for part in reset]
            return [*fresh, ("tlp.*", scaled)]
        # skorch gives a parameter the group of the first pattern it matches: what
        # Stage 1 did not transfer (the fresh head) keeps lr, everything else is scaled
        fresh = [(f"backbone.{name}", {"lr": self.lr}) for name in self.not_transferred_]
        return [*fresh, ("*", scaled)]

    def _rebuild_module(self):
        """An unfitted Stage 2 network of the fitted shape (for :func:`skeegvid.load`)."""
        kept = {k: self.__dict__[k] for k in ("not_transferred_",) if k in self.__dict__}
        pre = self.pretrainer_
        module = self._build_stage2(pre.module if pre is not None else self.module, pre)
        self.__dict__.update(kept)  # the builder recomputes it; keep the saved value
        return module

    # -- decisions -------------------------------------------------------------------
    def _window_scores(self, X) -> tuple[np.ndarray, np.ndarray]:
        out, counts = self._predict_windows(X, ["logits"])
        return out["logits"], counts

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        tags.input_tags.two_d_array = False
        return tags


def calibrate(decoder: EEGVIDClassifier, X_cal, y_cal, *, warm_start: bool = True, **params):
    """Adapt a fitted decoder to a new user with Stage 2 only (method §8).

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
