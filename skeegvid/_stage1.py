"""Which Stage 1 an ``EEGVIDClassifier`` fit runs, and what it shares with Stage 2.

``pretrain=True`` builds a default :class:`~skeegvid.TLPPretrainer` from the
classifier's own parameters (:data:`SHARED_WITH_STAGE1` and
:data:`INHERITED_BY_DEFAULT_STAGE1`); an unfitted pretrainer is cloned and
given the shared settings; a fitted (or frozen) one is used as is and only
checked. The handoff itself, one :class:`~skeegvid._prepared.PreparedTrials`
for both stages, happens in ``EEGVIDClassifier._fit``.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import clone
from sklearn.utils.validation import check_is_fitted

from .pretrain import TLPPretrainer

__all__ = [
    "INHERITED_BY_DEFAULT_STAGE1",
    "SHARED_WITH_STAGE1",
    "check_fitted_pretrainer",
    "default_pretrainer",
    "is_fitted",
    "make_pretrainer",
]

#: Parameters Stage 1 always takes from the classifier: they shape the one window
#: bank, split, input scaling and seed that both stages share.
SHARED_WITH_STAGE1 = ("window_size", "sfreq", "n_history", "scaling", "val_ratio", "random_state")
#: Further parameters the default pretrainer (``pretrain=True``) takes from the classifier.
INHERITED_BY_DEFAULT_STAGE1 = (
    "module",
    "latent_dim",
    "batch_size",
    "max_epochs",
    "patience",
    "device",
    "verbose",
    "module_kwargs",
)


def default_pretrainer(clf) -> TLPPretrainer:
    """The pretrainer of ``pretrain=True``: the classifier's settings, Stage 1's defaults."""
    names = SHARED_WITH_STAGE1 + INHERITED_BY_DEFAULT_STAGE1
    return TLPPretrainer(**{name: getattr(clf, name) for name in names})


def make_pretrainer(clf) -> TLPPretrainer | None:
    """The Stage 1 estimator a fit of ``clf`` uses (fitted or not), or None."""
    pretrain, frozen = _unwrap_frozen(clf.pretrain)
    if pretrain is False or pretrain is None:
        return None
    if pretrain is True:
        return default_pretrainer(clf)
    if not isinstance(pretrain, TLPPretrainer):
        raise TypeError(
            "pretrain must be True, False, a TLPPretrainer or a FrozenEstimator of one; "
            f"got {type(pretrain).__name__}."
        )
    if frozen or is_fitted(pretrain):
        return pretrain
    return _share_settings(clf, clone(pretrain))


def _share_settings(clf, pretrainer: TLPPretrainer) -> TLPPretrainer:
    """Give an unfitted pretrainer the classifier's :data:`SHARED_WITH_STAGE1` settings.

    One left at Stage 1's default takes the classifier's value; one set to
    another value contradicts it (the stages share one split), so it raises.
    """
    defaults = TLPPretrainer().get_params()
    for name in SHARED_WITH_STAGE1:
        mine, theirs = getattr(clf, name), getattr(pretrainer, name)
        if _same(theirs, mine):
            continue
        if not _same(theirs, defaults[name]):
            raise ValueError(
                f"The pretrainer has {name}={theirs!r} but the EEGVIDClassifier has "
                f"{name}={mine!r}. Both stages use one window bank, split and input scaling, "
                f"so Stage 1 takes the classifier's {name}: set it on the EEGVIDClassifier "
                "(and leave the pretrainer's at its default)."
            )
        pretrainer.set_params(**{name: mine})
    return pretrainer


def check_fitted_pretrainer(clf, pretrainer: TLPPretrainer) -> None:
    """Raise if a fitted pretrainer does not fit the classifier's data and history."""
    if pretrainer.n_chans_ != clf.n_chans_ or pretrainer.window_size_ != clf.window_size_:
        raise ValueError(
            f"The pretrainer was fitted on {pretrainer.n_chans_} channels x "
            f"{pretrainer.window_size_}-sample windows; this data has {clf.n_chans_} x "
            f"{clf.window_size_}."
        )
    if pretrainer.n_history != clf.n_history:
        raise ValueError(
            f"The pretrainer was fitted with n_history={pretrainer.n_history}; the "
            f"EEGVIDClassifier has n_history={clf.n_history}: give both the same."
        )


def is_fitted(estimator) -> bool:
    """Whether ``estimator`` has a fitted network."""
    try:
        check_is_fitted(estimator, "module_")
    except Exception:
        return False
    return True


def _unwrap_frozen(pretrain):
    """Return ``(estimator, frozen)`` for a possibly frozen pretrainer."""
    try:
        from sklearn.frozen import FrozenEstimator
    except ImportError:  # pragma: no cover - scikit-learn < 1.6
        return pretrain, False
    if isinstance(pretrain, FrozenEstimator):
        return pretrain.estimator, True
    return pretrain, False


def _same(a, b) -> bool:
    """Equal parameter values (a RandomState only equals itself)."""
    if a is b:
        return True
    if isinstance(a, np.random.RandomState) or isinstance(b, np.random.RandomState):
        return False
    return bool(a == b)
